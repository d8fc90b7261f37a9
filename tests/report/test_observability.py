import numpy as np
import polars as pl
import pyarrow as pa
import pytest

from softarm.cli import main
from softarm.lake.io import write_table
from softarm.lake.schema import EPISODES
from softarm.report.data import final_episodes
from softarm.report.observability import FAMILY, SETTINGS, observability, run_scores, setting_archs
from tests.report.conftest import SCENARIOS, episodes_table

NS = (4, 8)
SEEDS = range(5)
EPISODES_PER_RUN = 20
SUCCESS = {
    # (setting, arch): each seed's success rate, the same in every scenario and n.
    ("full", "ppo"): [0.75, 0.8, 0.85, 0.9, 0.95],
    ("full", "mappo"): [0.7, 0.75, 0.8, 0.85, 0.9],
    ("full", "mappo_nomsg"): [0.6, 0.65, 0.7, 0.75, 0.8],
    ("full", "ippo"): [0.6, 0.65, 0.7, 0.75, 0.8],
    ("k0", "mappo"): [0.5, 0.55, 0.6, 0.65, 0.7],  # full's MAPPO less 20 pp in every run
    ("k0", "mappo_nomsg"): [0.7, 0.65, 0.6, 0.55, 0.5],  # k0's MAPPO's runs, other seeds: exchangeable
    ("k0", "ippo"): [0.7, 0.65, 0.6, 0.55, 0.5],  # as mappo_nomsg
    ("k0_neighbours", "mappo"): [0.6, 0.65, 0.7, 0.75, 0.8],  # k0's MAPPO plus 10 pp
}
DISTANCE = {("full", "mappo"): 0.05, ("k0", "mappo"): 0.08}
"""Final distance [m] of every episode of a run, plus 1 mm per seed (0.06 m where not given)."""


def _run_episodes(rng, setting, arch, seed, scenario):
    table = episodes_table(rng, EPISODES_PER_RUN, 0.5, 0.3, scenario)
    successes = round(SUCCESS[setting, arch][seed] * EPISODES_PER_RUN)
    distance = DISTANCE.get((setting, arch), 0.06) + 0.001 * seed
    table = table.set_column(table.schema.get_field_index("success"), "success", pa.array(np.arange(20) < successes))
    index = table.schema.get_field_index("final_distance")
    return table.set_column(index, "final_distance", pa.array(np.full(EPISODES_PER_RUN, distance)))


@pytest.fixture(scope="module")
def setting_lakes(tmp_path_factory):
    """One lake per setting (full, k0, k0_neighbours) under the plain arch names, as the workflow writes them."""
    root = tmp_path_factory.mktemp("observability")
    rng = np.random.default_rng(0)
    lakes = {}
    for (setting, arch), _ in SUCCESS.items():
        lake = lakes.setdefault(setting, root / setting / "results" / "lake")
        for n in NS:
            for seed in SEEDS:
                for scenario in SCENARIOS:
                    cell = {"arch": arch, "n": n, "seed": seed, "scenario": scenario, "update": 4}
                    table = _run_episodes(rng, setting, arch, seed, scenario)
                    write_table(lake, EPISODES, cell, "part-0.parquet", table)
    return lakes


@pytest.fixture(scope="module")
def result(setting_lakes):
    runs = run_scores({label: final_episodes(lake) for label, lake in setting_lakes.items()})
    return observability(runs, n_boot=200, permutations=2000)


def _row(rows, comparison, metric, n):
    (row,) = [r for r in rows if r["comparison"] == comparison and r["metric"] == metric and r["n"] == n]
    return row


def test_the_family_is_declared_once_and_names_only_known_settings():
    assert len(FAMILY) == 16 and len({c.name for c in FAMILY}) == 16
    assert {side.setting for c in FAMILY for side in (c.x, c.y)} == set(SETTINGS)
    assert setting_archs("full") == ["ppo", "mappo", "ippo"] and setting_archs("k0_neighbours") == ["mappo"]
    controls = [c.name for c in FAMILY if c.question.startswith("control")]
    assert controls == ["mappo (full) vs ppo (full)", "ippo (full) vs ppo (full)"]
    assert setting_archs("k1") == ["mappo", "ippo", "mappo_nomsg"]
    with pytest.raises(ValueError, match="unknown setting 'k2'"):
        setting_archs("k2")


def test_differences_are_in_units_per_n_and_pooled(result):
    rows, _ = result
    for n in ("4", "8", "pooled"):
        cost = _row(rows, "mappo (k0) vs mappo (full)", "success_rate", n)
        assert cost["difference"] == pytest.approx(-20.0) and cost["unit"] == "pp"
        assert cost["difference_low"] <= -20.0 <= cost["difference_high"]
        assert (cost["runs_x"], cost["runs_y"]) == ((10, 10) if n == "pooled" else (5, 5))
        distance = _row(rows, "mappo (k0) vs mappo (full)", "final_distance", n)
        assert distance["difference"] == pytest.approx(30.0) and distance["unit"] == "mm"
        chain = _row(rows, "mappo (k0_neighbours) vs mappo (k0)", "success_rate", n)
        assert chain["difference"] == pytest.approx(10.0)
    # k0's MAPPO's runs are below full's but for one pair that ties (70 % both): P = 0.5 / 25; on
    # distance every run of k0 is farther.
    assert _row(rows, "mappo (k0) vs mappo (full)", "success_rate", "4")["p_x_better"] == pytest.approx(0.02)
    assert _row(rows, "mappo (k0) vs mappo (full)", "final_distance", "pooled")["p_x_better"] == 0.0
    same = _row(rows, "mappo (k0) vs ippo (k0)", "success_rate", "8")
    assert same["difference"] == pytest.approx(0.0) and same["p_x_better"] == pytest.approx(0.5, abs=0.1)


def test_a_large_effect_survives_holm_and_an_exchangeable_comparison_does_not(result):
    rows, _ = result
    pooled = [r for r in rows if r["n"] == "pooled"]
    assert len(pooled) == 18  # 9 comparisons run (the two controls among them) x 2 metrics: Holm's family
    cost = _row(rows, "mappo (k0) vs mappo (full)", "success_rate", "pooled")
    assert cost["p"] == pytest.approx(1 / 2001) and not cost["exact"] and cost["labellings"] == 2000
    assert cost["p_holm"] == pytest.approx(18 / 2001) and cost["verdict"] == "X worse"
    assert cost["p_floor"] == pytest.approx(1 / 2001)  # Monte Carlo: 252^2 relabellings > 2000
    assert _row(rows, "mappo (k0) vs mappo (full)", "final_distance", "pooled")["verdict"] == "X worse"
    assert _row(rows, "mappo (k0) vs ppo (full)", "success_rate", "pooled")["verdict"] == "X worse"
    for comparison in ("mappo (k0) vs mappo_nomsg (k0)", "mappo (k0) vs ippo (k0)"):
        null = _row(rows, comparison, "success_rate", "pooled")
        assert null["p"] > 0.5 and null["p_holm"] > 0.5 and null["verdict"] == "no difference shown"
    assert all(r["p_holm"] >= r["p"] for r in pooled)
    assert all("p_holm" not in r for r in rows if r["n"] != "pooled")  # per n: effect sizes only


def test_per_n_intervals_resample_whole_trainings(result):
    from softarm.stats import run_mean_difference

    rows, _ = result
    # Every seed scores the same in each scenario: its three scores are resampled together.
    x = 100 * np.tile(np.array(SUCCESS["k0", "mappo"])[:, None], len(SCENARIOS))
    y = 100 * np.tile(np.array(SUCCESS["full", "mappo"])[:, None], len(SCENARIOS))
    row = _row(rows, "mappo (k0) vs mappo (full)", "success_rate", "4")
    whole = run_mean_difference(x, y, n_boot=200, groups=[0] * len(SCENARIOS))
    assert (row["difference_low"], row["difference_high"]) == pytest.approx(whole[1:])
    assert whole[1:] != pytest.approx(run_mean_difference(x, y, n_boot=200)[1:])


def test_three_runs_a_side_give_each_n_its_permutation_p(setting_lakes):
    from softarm.report.observability_render import observability_markdown

    runs = run_scores({label: final_episodes(lake) for label, lake in setting_lakes.items()})
    rows, skipped = observability(runs.filter(pl.col("seed") < 3), n_boot=50, permutations=500)
    cost = _row(rows, "mappo (k0) vs mappo (full)", "final_distance", "4")
    assert cost["p"] == pytest.approx(0.1) and cost["p_floor"] == pytest.approx(0.1)  # 2 of C(6, 3)
    assert all(r["p"] is not None for r in rows if r["n"] != "pooled")
    table = observability_markdown(rows, skipped, {}, 500, 50, 0)
    assert "+30.0 [" in table and " mm (unreliable) |" in table and "| 0.1000 (smallest 0.1000) |" in table
    assert "**3 or fewer runs a side:**" in table
    five = observability(runs, n_boot=20, permutations=100)[0]
    assert all(r.get("p") is None for r in five if r["n"] != "pooled")


def test_comparisons_without_their_settings_are_listed_as_not_run(result):
    _, skipped = result
    assert [s["comparison"] for s in skipped] == [c.name for c in FAMILY if "k1" in c.name]
    assert skipped[0]["reason"] == "no runs of mappo (k1), mappo_nomsg (k1)"


def test_a_training_missing_a_scenario_is_refused(setting_lakes):
    runs = run_scores({"k0": final_episodes(setting_lakes["k0"])})
    runs = runs.filter(~((pl.col("arch") == "ippo") & (pl.col("seed") == 2) & (pl.col("scenario") == "nominal")))
    with pytest.raises(ValueError, match=r"ippo \(k0\) n=4: seeds \[2\] lack a score"):
        observability(runs, n_boot=10, permutations=10)


def _cli(tmp_path, *settings, extra=()):
    out, fig = tmp_path / "tables" / "observability", tmp_path / "figures" / "observability.png"
    argv = ["report", "observability", *(a for s in settings for a in ("--setting", s))]
    argv += ["--out", str(out), "--figure", str(fig), "--n-boot", "50", "--permutations", "500", *extra]
    return main(argv), out, fig


def test_report_observability_writes_table_csv_and_figure(setting_lakes, tmp_path, capsys):
    code, out, fig = _cli(tmp_path, *(f"{label}={lake}" for label, lake in setting_lakes.items()))
    assert code == 0, capsys.readouterr().err
    table = out.with_suffix(".md").read_text()
    assert "**Local observability: X vs Y over training runs.**" in table and "Holm" in table
    cost = "| mappo (k0) vs mappo (full) | cost of local observation | success | pooled (4 8) | 10, 10 | -20.0 ["
    assert cost in table
    assert "Not run" in table and "- mappo (k1) vs ippo (k1) (messages): no runs of" in table
    assert "No verdict can be reached" not in table  # 12 tests x 1/501 < 0.05
    csv = pl.read_csv(out.with_suffix(".csv"))
    assert csv.height == 9 * 2 * 3  # comparisons x metrics x (two n and the pooled test)
    assert csv.filter(pl.col("n") == "pooled")["p_holm"].null_count() == 0
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # --n keeps one n: the pooled test is that n's, 5 vs 5 runs, whose 252 relabellings are fewer
    # than --permutations: enumerated, and at best 2/252 (distance); on success, a run of each at
    # 70 % can swap labels and give T again: 4/252.
    lakes = [f"{label}={setting_lakes[label]}" for label in ("full", "k0")]
    code, out, _ = _cli(tmp_path / "one", *lakes, extra=("--n", "4"))
    cost = pl.read_csv(out.with_suffix(".csv")).filter(
        (pl.col("comparison") == "mappo (k0) vs mappo (full)") & (pl.col("n") == "pooled")
    )
    assert code == 0 and cost["exact"].to_list() == [True, True] and cost["labellings"].to_list() == [252, 252]
    assert cost["p"].to_list() == pytest.approx([4 / 252, 2 / 252])
    # 6 comparisons (the two controls among them) x 2 metrics with a floor of 2/252 each: Holm
    # cannot go below 12 x 2/252 > 0.05,
    # which the table says rather than letting "no difference shown" read as equality.
    assert cost["p_floor"].to_list() == pytest.approx([2 / 252, 2 / 252])
    assert "**No verdict can be reached with these trainings:** the smallest p a test here can give is 0.0079" in (
        out.with_suffix(".md").read_text()
    )
    assert "no adjusted p can be below 0.095 > 0.05" in out.with_suffix(".md").read_text()


@pytest.mark.parametrize(
    ("setting", "message"),
    [
        ("k2={full}", "--setting 'k2={full}': unknown label 'k2'"),
        ("k0={missing}", "--setting lake"),
        ("{full}", "--setting '"),
        ("k0={empty}", "--setting k0: the lake"),
    ],
)
def test_report_observability_refuses_bad_settings_in_one_line(setting_lakes, tmp_path, capsys, setting, message):
    empty = tmp_path / "empty"
    empty.mkdir()
    paths = {"full": setting_lakes["full"], "missing": tmp_path / "nope", "empty": empty}
    code, out, _ = _cli(tmp_path, f"full={setting_lakes['full']}", setting.format(**paths))
    err = capsys.readouterr().err
    assert code != 0 and message.format(**paths) in err and len(err.strip().splitlines()) == 1
    assert not out.with_suffix(".md").exists()


def test_report_observability_names_a_setting_without_runs(setting_lakes, tmp_path, capsys):
    code, _, _ = _cli(tmp_path, f"full={setting_lakes['full']}", f"k0={setting_lakes['k0']}", extra=("--n", "12"))
    err = capsys.readouterr().err
    assert code != 0 and "--setting full: the lake" in err and "no learner runs" in err
    code, _, _ = _cli(tmp_path, f"full={setting_lakes['full']}", f"full={setting_lakes['k0']}")
    assert code != 0 and "--setting 'full' is given twice" in capsys.readouterr().err
    code, _, _ = _cli(tmp_path, f"k0_neighbours={setting_lakes['k0_neighbours']}")  # its comparisons need k0 or full
    err = capsys.readouterr().err
    assert code != 0 and "no comparison of the family can be run" in err and len(err.strip().splitlines()) == 1


def test_swapped_setting_labels_are_refused_by_the_runs_provenance(setting_lakes, tmp_path, capsys):
    """The episodes do not say how their learners observed; the trainings' provenance does."""
    import shutil

    from softarm.lake.schema import PROVENANCE

    swapped = tmp_path / "k0" / "results" / "lake"
    shutil.copytree(setting_lakes["k0"], swapped)
    recorded = {"observation": "full", "messages": "mean_field"}  # what the full setting's trainings record
    row = {field.name: [recorded.get(field.name, "unknown")] for field in PROVENANCE.schema}
    for n in NS:
        for seed in SEEDS:
            cell = {"arch": "mappo", "n": n, "seed": seed}
            write_table(swapped, PROVENANCE, cell, "part-0.parquet", pa.table(row, schema=PROVENANCE.schema))
    code, out, _ = _cli(tmp_path, f"full={setting_lakes['full']}", f"k0={swapped}")
    err = capsys.readouterr().err
    assert code == 2 and err == (
        "softarm report: error: --setting k0: mappo n=4 seed=0 was trained with observation full, not k0's "
        "local k=0 (its recorded provenance)\n"
    )
    assert not out.with_suffix(".md").exists()
