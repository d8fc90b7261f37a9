import shutil

import numpy as np
import polars as pl
import pytest

from softarm.cli import main
from softarm.lake.io import write_table
from softarm.lake.schema import EPISODES
from softarm.report.compare import compare, compare_sooner, verdict
from softarm.report.data import final_episodes
from tests.report.conftest import episodes_table, steps_to_level_rows


def _copy_with(synthetic_lake, tmp_path, name, p_success, distance):
    """The synthetic lake, with mappo n=8's nominal episodes replaced (success ``p_success``)."""
    lake = tmp_path / name
    shutil.copytree(synthetic_lake["lake"], lake)
    rng = np.random.default_rng(1)
    for seed in (0, 1):
        cell = {"arch": "mappo", "n": 8, "seed": seed, "scenario": "nominal", "update": 4}
        write_table(lake, EPISODES, cell, "part-0.parquet", episodes_table(rng, 200, p_success, distance, "nominal"))
    return lake


def _nominal(lake):
    return final_episodes(lake).filter(pl.col("scenario") == "nominal")


def test_identical_lakes_are_within_noise_and_a_worse_cell_is_flagged(synthetic_lake, tmp_path):
    same = _nominal(synthetic_lake["lake"])
    rows = compare({"fp32": same, "bf16": same}, "fp32", "bf16", n_boot=200)
    assert [(r["arch"], r["n"]) for r in rows] == [
        ("ppo", 2),
        ("ppo", 4),
        ("ppo", 8),
        ("mappo", 2),
        ("mappo", 4),
        ("mappo", 8),
    ]
    for r in rows:
        assert r["p_bf16_better_success"] == 0.5 and r["p_bf16_better_distance"] == 0.5
        assert r["success_fp32"] == r["success_bf16"] and r["verdict"] == "within noise"
        assert r["success_fp32_low"] <= r["success_fp32"] <= r["success_fp32_high"]
    worse = _nominal(_copy_with(synthetic_lake, tmp_path, "bf16", 0.05, 0.6))
    rows = {(r["arch"], r["n"]): r for r in compare({"fp32": same, "bf16": worse}, "fp32", "bf16", n_boot=200)}
    assert rows["mappo", 8]["verdict"] == "worse" and rows["mappo", 8]["p_bf16_better_success_high"] < 0.5
    assert rows["mappo", 4]["verdict"] == "within noise"
    # The same two lakes the other way round: the other lake is now the better one.
    rows = {(r["arch"], r["n"]): r for r in compare({"fp32": worse, "bf16": same}, "fp32", "bf16", n_boot=200)}
    assert rows["mappo", 8]["verdict"] == "better" and rows["mappo", 8]["p_bf16_better_success_low"] > 0.5


def test_verdict_of_each_direction_pair():
    assert verdict([0, 0], seeds=2) == "within noise"
    assert verdict([1, 0], seeds=2) == "better"
    assert verdict([0, -1], seeds=3) == "worse"
    assert verdict([1, -1], seeds=2) == "mixed"
    assert verdict([-1, -1], seeds=1) is None


def test_every_scenario_asked_for_is_compared_in_its_own_rows(synthetic_lake):
    episodes = final_episodes(synthetic_lake["lake"])
    rows = compare({"default": episodes, "paper": episodes}, "default", "paper", n_boot=50)
    assert {r["scenario"] for r in rows} == {"nominal", "disturbance", "actuator_failure"}
    assert {"success_default", "success_paper", "p_paper_better_distance"} <= set(rows[0])


def _compare_cli(tmp_path, base, other, *extra):
    out, fig = tmp_path / "cmp", tmp_path / "cmp.png"
    argv = ["report", "compare", "--base", base, "--other", other, "--out", str(out), "--figure", str(fig)]
    return main([*argv, "--n-boot", "100", *extra]), out, fig


def test_report_compare_writes_table_csv_and_figure(synthetic_lake, tmp_path):
    bf16 = _copy_with(synthetic_lake, tmp_path, "bf16", 0.05, 0.6)
    code, out, fig = _compare_cli(
        tmp_path, f"fp32={synthetic_lake['lake']}", f"bf16={bf16}", "--scenario", "nominal", "disturbance"
    )
    assert code == 0
    table = out.with_suffix(".md").read_text()
    assert "| nominal | mappo | 8 | 2 |" in table and "| disturbance | mappo | 8 | 2 |" in table
    assert table.count("| worse |") == 1 and "P(bf16 better) success" in table
    assert pl.read_csv(out.with_suffix(".csv")).height == 12
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("base", "other", "message"),
    [
        ("fp32={lake}", "bf16={missing}", "--other lake"),
        ("{lake}", "bf16={lake}", "--base '"),
        ("FP32={lake}", "bf16={lake}", "--base 'FP32="),
        ("fp32={lake}", "fp32={lake}", "the same label 'fp32'"),
    ],
)
def test_report_compare_refuses_bad_lakes_in_one_line(synthetic_lake, tmp_path, capsys, base, other, message):
    paths = {"lake": synthetic_lake["lake"], "missing": tmp_path / "nope"}
    code, out, _ = _compare_cli(tmp_path, base.format(**paths), other.format(**paths))
    err = capsys.readouterr().err
    assert code != 0 and message in err and len(err.strip().splitlines()) == 1
    assert not out.with_suffix(".md").exists()


def test_only_seeds_of_both_lakes_are_compared_and_one_seed_is_not_judged(synthetic_lake, tmp_path):
    same = _nominal(synthetic_lake["lake"])
    worse = _nominal(_copy_with(synthetic_lake, tmp_path, "bf16", 0.05, 0.6))
    rows = compare({"fp32": same.filter(pl.col("seed") == 0), "bf16": worse}, "fp32", "bf16", n_boot=100)
    cell = {(r["arch"], r["n"]): r for r in rows}["mappo", 8]
    assert cell["seeds"] == 1 and cell["episodes_bf16"] == cell["episodes_fp32"] == 200
    assert cell["p_bf16_better_success_high"] < 0.5 and cell["verdict"] is None
    one, other = same.filter(pl.col("seed") == 0), same.filter(pl.col("seed") == 1)
    assert compare({"fp32": one, "bf16": other}, "fp32", "bf16") == []


def test_sample_efficiency_compares_the_seeds_of_both_lakes_per_arch():
    base = steps_to_level_rows({("ppo", 2): [40.0, 60.0, 80.0, 10.0], ("ppo", 8): [50.0], ("mappo", 2): [20.0, 20.0]})
    other = steps_to_level_rows({("ppo", 2): [20.0, 30.0, None], ("ppo", 8): [10.0], ("ippo", 2): [5.0, 5.0]})
    rows = compare_sooner({"grid": base, "stagger": other}, "grid", "stagger", n_boot=200)
    # ppo n=2 on seeds 0-2 only (seed 3 is in the base lake alone): 20 < 40, 60, 80; 30 < 40, 60, 80;
    # censored > all three: 6 of 9 pairs. n=8 has one shared seed: not pooled. No other arch is in both.
    assert [(r["arch"], r["seeds_per_n"]) for r in rows] == [("ppo", {2: 3})]
    assert rows[0]["p_x_sooner"] == pytest.approx(6 / 9) and rows[0]["ci_low"] <= 6 / 9 <= rows[0]["ci_high"]
    assert (rows[0]["x"], rows[0]["y"]) == ("stagger", "grid")


def test_report_compare_adds_the_sample_efficiency_of_both_curves(synthetic_lake, tmp_path, capsys):
    lake, curves = synthetic_lake["lake"], str(synthetic_lake["curves"])
    code, out, _ = _compare_cli(tmp_path, f"a={lake}", f"b={lake}", "--curves", curves, curves)
    table = out.with_suffix(".md").read_text()
    assert code == 0 and "**Sample efficiency, a vs b**" in table
    # The same trainings on both sides: P(b sooner) = P(a sooner) = 1/2 by symmetry.
    assert "| ppo | 0.50 [" in table and "| mappo | 0.50 [" in table
    code, out, _ = _compare_cli(tmp_path / "x", f"a={lake}", f"b={lake}", "--curves", curves, str(tmp_path / "no"))
    assert code != 0 and "--curves" in capsys.readouterr().err and not out.with_suffix(".md").exists()


def _with_provenance(lake, **values):
    """``lake`` with a provenance row per training: equal everywhere but for ``values``."""
    import pyarrow as pa

    from softarm.lake.schema import PROVENANCE

    row = {field.name: "same" for field in PROVENANCE.schema} | values
    for arch in ("ppo", "mappo"):
        for n in (2, 4, 8):
            for seed in (0, 1):
                partition = {"arch": arch, "n": n, "seed": seed}
                write_table(
                    lake, PROVENANCE, partition, "part-0.parquet", pa.Table.from_pylist([row], PROVENANCE.schema)
                )
    return lake


def test_report_compare_lists_what_else_differs_beside_its_factor(synthetic_lake, tmp_path):
    fp32 = _with_provenance(_copy_with(synthetic_lake, tmp_path, "fp32", 0.95, 0.4), precision="fp32", code_hash="a")
    bf16 = _with_provenance(_copy_with(synthetic_lake, tmp_path, "bf16", 0.05, 0.6), precision="bf16", code_hash="b")
    code, out, _ = _compare_cli(tmp_path, f"fp32={fp32}", f"bf16={bf16}", "--factor", "precision")
    assert code == 0
    table = out.with_suffix(".md").read_text()
    assert "- mappo: *bf16 against fp32: besides precision, code (bf16: b; fp32: a) differ*" in table
    assert "association" in table and "precision (" not in table

    _with_provenance(bf16, precision="bf16", code_hash="a")
    _compare_cli(tmp_path, f"fp32={fp32}", f"bf16={bf16}", "--factor", "precision")
    assert "- ppo: *bf16 against fp32:* nothing but precision differs" in out.with_suffix(".md").read_text()
