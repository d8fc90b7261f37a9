"""``softarm workflow``: plumbing steps of the Snakemake workflow that are neither training,
evaluation nor report: writing a config section for the jobs, creating the MLflow store, opening
the MLflow UI on its runs, publishing a finished workflow's results, and carrying unfinished
trainings' progress to another machine."""

from __future__ import annotations

import argparse
import json

from softarm.atomic import write_text


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("workflow", help="workflow plumbing: config files for the jobs, the MLflow store")
    sub = parser.add_subparsers(dest="step", required=True, metavar="STEP")

    write = sub.add_parser("write-config", help="write a JSON mapping as a YAML config file")
    write.add_argument("--mapping", required=True, help="the mapping, as JSON")
    write.add_argument("--out", required=True, help="YAML path")
    write.set_defaults(func=_write_config)

    init = sub.add_parser(
        "init-tracking",
        help="create the MLflow store and experiment once, before any training "
        "(never fails: a bad store is one warning)",
    )
    init.add_argument("--uri", help="tracking URI (default: MLFLOW_TRACKING_URI or sqlite:///mlflow.db here)")
    init.add_argument("--out", required=True, help="JSON file recording the URI and experiment id")
    init.set_defaults(func=_init_tracking)

    ui = sub.add_parser(
        "ui",
        help="start `mlflow ui` on the workflow's store and print the page of its training runs "
        "(MLflow's own start page, in a new browser, is its GenAI one)",
    )
    ui.add_argument("--uri", help="tracking URI (default: MLFLOW_TRACKING_URI or sqlite:///mlflow.db here)")
    ui.add_argument("--host", default="127.0.0.1", help="address the server listens on (default: %(default)s)")
    ui.add_argument("--port", type=int, default=5000, help="its port (default: %(default)s)")
    ui.add_argument("--open", action="store_true", help="open the page in the default browser too")
    ui.set_defaults(func=_ui)

    publish = sub.add_parser(
        "publish",
        help="copy what the tables and figures are made of (lake, curves, run summaries) into a new "
        "folder, where `snakemake --directory DIR --config from_lake=true` remakes them",
    )
    publish.add_argument("--from", dest="workdir", default=".", help="the workflow directory (default: here)")
    publish.add_argument("--out", required=True, help="the new folder (with --add: a published one)")
    publish.add_argument(
        "--add",
        action="store_true",
        help="add the lake partitions, run summaries and benchmarks that the published folder --out "
        "lacks (e.g. more seeds); a file it has must be identical",
    )
    publish.add_argument(
        "--n", nargs="+", type=int, help="with --add: only the cells of these section counts (default: every cell)"
    )
    publish.add_argument(  # not args.command: that is the CLI's command name, which its errors begin with
        "--command", dest="made_by", help="manifest.json: the command that made the workflow directory"
    )
    publish.add_argument("--wall-time", type=float, help="manifest.json: that command's wall time, in seconds")
    publish.add_argument("--regenerate", help="manifest.json: the command that remakes the tables from the lake")
    publish.set_defaults(func=_publish)

    save = sub.add_parser(
        "save-progress",
        help="copy the newest resume checkpoint of every unfinished training into a progress folder "
        "(replacing older copies, dropping those of finished trainings), so a lost machine costs little",
    )
    save.add_argument("--from", dest="workdir", default=".", help="the workflow directory (default: here)")
    save.add_argument("--to", dest="progress", required=True, help="the progress folder")
    save.set_defaults(func=_save_progress)

    restore = sub.add_parser(
        "restore-progress",
        help="put a progress folder's trainings back into a workflow directory (where it has no newer "
        "state), so the workflow resumes them",
    )
    restore.add_argument("--from", dest="progress", required=True, help="the progress folder")
    restore.add_argument("--to", dest="workdir", default=".", help="the workflow directory (default: here)")
    restore.set_defaults(func=_restore_progress)


def _write_config(args: argparse.Namespace) -> int:
    import yaml

    try:
        mapping = json.loads(args.mapping)
    except json.JSONDecodeError as err:
        raise ValueError(f"--mapping is not valid JSON: {err}") from None
    if not isinstance(mapping, dict):
        raise ValueError("--mapping must hold a mapping")
    write_text(args.out, yaml.safe_dump(mapping, sort_keys=True))
    return 0


def _init_tracking(args: argparse.Namespace) -> int:
    """Never fails: a store that is unusable now costs one warning, and the workflow goes on."""
    from softarm.tracking import EXPERIMENT, Tracker

    tracker = Tracker(
        args.uri or None,
        fallback="the workflow goes on; every metric is in the results lake "
        "(`softarm lake log-mlflow` logs it once the store works)",
    )
    experiment_id = tracker.open_experiment()
    write_text(
        args.out,
        json.dumps({"tracking_uri": tracker.uri, "experiment": EXPERIMENT, "experiment_id": experiment_id}) + "\n",
    )
    return 0


def _ui(args: argparse.Namespace) -> int:
    from softarm.tracking import default_tracking_uri
    from softarm.tracking.ui import serve

    return serve(args.uri or default_tracking_uri(), args.host, args.port, args.open)


def _save_progress(args: argparse.Namespace) -> int:
    from softarm.progress import save

    for line in save(args.workdir, args.progress) or ["nothing to save: every saved copy is current"]:
        print(line)
    return 0


def _restore_progress(args: argparse.Namespace) -> int:
    from softarm.progress import restore

    for line in restore(args.progress, args.workdir) or ["nothing to restore: the workflow directory is as new"]:
        print(line)
    return 0


def _publish(args: argparse.Namespace) -> int:
    from softarm.publish import add, publish

    if args.add:
        sizes = add(args.workdir, args.out, args.n)
    elif args.n:
        raise ValueError("--n: only with --add (a new folder holds the whole workflow directory)")
    else:
        sizes = publish(args.workdir, args.out, args.made_by, args.wall_time, args.regenerate)
    for part, size in sizes.items():
        print(f"{size / 1e6:8.2f} MB  {part}")
    print(f"{sum(sizes.values()) / 1e6:8.2f} MB  in {args.out}")
    return 0
