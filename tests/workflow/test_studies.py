"""A published study is a workflow target (workflow/rules/studies.smk): dry runs of `snakemake study`
in a remedy's folder beside its base, the ablation folder two levels up (as in docs/results)."""

from pathlib import Path

from softarm.layout import WorkflowDir
from tests.workflow.workflow_helpers import REPO, checked_config, job_counts, plant_sources, snakemake

GRID = {"arch": ("ppo", "mappo"), "n": (2, 8), "seed": (0, 1, 2)}
NOMINAL_ONLY = "grid={scenarios: [nominal]}"  # the remedies ran the nominal scenario only


def _published(root: Path, override: str, *config: str) -> None:
    """What the published folder ``root`` holds for the override and ``--config`` entries (and
    the folders its study reads): a from_lake run refuses a folder that lacks a cell of its grid."""
    plant_sources(root, checked_config(REPO / "workflow/overrides" / override, config=("from_lake=true", *config)))


def _lake_folders(root: Path, scenarios: tuple[str, ...]) -> None:
    """The partition folders a published workflow directory holds for GRID (empty: a dry run reads none)."""
    folder = WorkflowDir(root)
    for arch in GRID["arch"]:
        for n in GRID["n"]:
            for seed in GRID["seed"]:
                folder.training(arch, n, seed).mkdir(parents=True)
                folder.cell(folder.curves, "episodes", arch, n, seed, "nominal").mkdir(parents=True)
                for scenario in scenarios:
                    folder.cell(None, "episodes", arch, n, seed, scenario).mkdir(parents=True)


def test_a_remedy_study_is_remade_from_its_lake_and_its_bases(workdir):
    base = workdir / "ablation"
    _lake_folders(base, ("nominal", "disturbance", "actuator_failure"))
    remedy = base / "remedies" / "stagger"
    _lake_folders(remedy, ("nominal",))
    _published(remedy, "stagger.yaml", NOMINAL_ONLY)
    result = snakemake(
        workdir, "study", "-n", "-p", "--directory", str(remedy), "--configfile", "config.yaml",
        "workflow/overrides/stagger.yaml", "--config", "from_lake=true", NOMINAL_ONLY,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    output = result.stdout + result.stderr
    assert job_counts(output) == {
        "aggregate": 1,
        "sample_efficiency": 1,
        "compare_base": 1,
        "base_aggregate": 1,
        "base_sample_efficiency": 1,
        "study": 1,
    }  # no log_std: it reads the checkpoints, which a published folder lacks
    assert "output: results/tables/vs_grid.md, results/tables/vs_grid.csv, results/figures/vs_grid.png" in output
    assert "--base grid=../../results/lake --other stagger=results/lake" in output.replace("'", "")


def test_a_fresh_study_run_trains_and_reads_the_checkpoints(workdir):
    base = workdir / "ablation"
    _lake_folders(base, ("nominal", "disturbance", "actuator_failure"))
    remedy = base / "remedies" / "stagger"
    remedy.mkdir(parents=True)
    result = snakemake(
        workdir, "study", "-n", "--directory", str(remedy), "--configfile", "config.yaml",
        "workflow/overrides/stagger.yaml", "--config", NOMINAL_ONLY, "budget=smoke",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    counts = job_counts(result.stdout + result.stderr)
    assert counts["train"] == 12 and counts["log_std"] == 1 and counts["compare_base"] == 1
    assert "rule all" not in result.stdout  # a study is asked for by name


def test_without_a_study_section_the_target_is_empty(workdir):
    result = snakemake(workdir, "study", "-n", "--config", "budget=smoke")
    assert result.returncode == 0, result.stderr[-3000:]
    assert job_counts(result.stdout + result.stderr) == {"study": 1}


def _cells(root: Path, archs: tuple[str, ...], ns: tuple[int, ...], seeds: tuple[int, ...]) -> None:
    """The final-evaluation partition folders of a published folder for those cells, all scenarios."""
    folder = WorkflowDir(root)
    for arch in archs:
        for n in ns:
            for seed in seeds:
                for scenario in ("nominal", "disturbance", "actuator_failure"):
                    folder.cell(None, "episodes", arch, n, seed, scenario).mkdir(parents=True)


def test_the_local_observability_study_reads_its_five_settings_published_folders(workdir):
    ns, seeds = (4, 8, 12), (0, 1, 2, 3, 4)
    _cells(workdir / "ablation", ("ppo", "mappo", "mappo_nomsg", "ippo"), ns, seeds)
    local = workdir / "local_observability"
    for setting in ("k0", "k1"):
        _cells(local / setting, ("mappo", "mappo_nomsg", "ippo"), ns, seeds)
    for setting in ("k0_neighbours", "k1_neighbours"):
        _cells(local / setting, ("mappo",), ns, seeds)
    _published(local / "k0", "local_observability_k0.yaml")
    result = snakemake(
        workdir, "study", "-n", "-p", "--directory", str(local / "k0"), "--configfile", "config.yaml",
        "workflow/overrides/local_observability_k0.yaml", "--config", "from_lake=true",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    output = (result.stdout + result.stderr).replace("'", "")
    assert job_counts(output) == {"observability": 1, "study": 1}
    for setting, lake in (
        ("full", "../../ablation/results/lake"),
        ("k0", "results/lake"),
        ("k1", "../k1/results/lake"),
        ("k0_neighbours", "../k0_neighbours/results/lake"),
        ("k1_neighbours", "../k1_neighbours/results/lake"),
    ):
        assert f"--setting {setting}={lake}" in output, setting


def test_a_sampled_target_workflow_makes_the_workspace_analysis(workdir):
    folder = workdir / "workspace"
    _cells(folder, ("ppo", "mappo", "ippo", "mappo_nomsg", "random", "scripted"), (2, 4, 8, 12), (0, 1, 2, 3, 4))
    config = WorkflowDir(folder).config_dir / "env.yaml"  # published beside the lake: the family's ranges
    config.parent.mkdir(parents=True)
    config.write_text("task: {target_mode: sampled}\n")
    _published(folder, "workspace.yaml")
    table = str(WorkflowDir().table("workspace"))
    result = snakemake(
        workdir, "-n", table, "--directory", str(folder), "--configfile", "config.yaml",
        "workflow/overrides/workspace.yaml", "--config", "from_lake=true",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    assert job_counts(result.stdout + result.stderr)["workspace"] == 1
    fixed = snakemake(workdir, "-n", table, "--config", "budget=smoke")  # the paper's fixed target
    assert fixed.returncode != 0 and "MissingRuleException" in fixed.stdout + fixed.stderr  # no rule makes it


def test_a_reduced_observability_study_reads_the_settings_and_archs_it_ran(workdir):
    ns, seeds = (4, 8), (0, 1, 2)
    _cells(workdir / "ablation", ("ppo", "mappo", "mappo_nomsg", "ippo"), ns, seeds)
    k0 = workdir / "local_observability" / "k0"
    _cells(k0, ("mappo", "mappo_nomsg"), ns, seeds)  # no IPPO, no sibling settings
    grid = "grid={archs: [mappo, mappo_nomsg], n: [4, 8], seeds: [0, 1, 2]}"
    dropped = "study={settings: {k1: null, k0_neighbours: null, k1_neighbours: null}}"
    _published(k0, "local_observability_k0.yaml", grid, dropped)
    result = snakemake(
        workdir, "study", "-n", "-p", "--directory", str(k0), "--configfile", "config.yaml",
        "workflow/overrides/local_observability_k0.yaml", "--config", "from_lake=true", grid, dropped,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-3000:]
    output = (result.stdout + result.stderr).replace("'", "")
    assert job_counts(output) == {"observability": 1, "study": 1}
    assert "--setting full=../../ablation/results/lake --setting k0=results/lake --out" in output
    assert "--n 4 8 --seeds 0 1 2" in output


def test_an_observability_study_whose_own_grid_runs_none_of_its_archs_is_refused(workdir):
    k0 = workdir / "local_observability" / "k0"
    k0.mkdir(parents=True)
    result = snakemake(
        workdir, "study", "-n", "--directory", str(k0), "--configfile", "config.yaml",
        "workflow/overrides/local_observability_k0.yaml", "--config", "from_lake=true", "grid={archs: [ppo]}",
    )  # fmt: skip
    assert result.returncode != 0
    assert "study.settings: k0 is this directory, whose grid.archs run none of" in result.stdout + result.stderr
