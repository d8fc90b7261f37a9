"""What else differs between two run sets: recorded provenance, read back, compared, worded."""

import json

import polars as pl

from softarm.report.confounds import confound_note, differences, read_provenance, run_records
from softarm.rl.provenance import PROVENANCE_KEYS, UNKNOWN, from_summary

BASE = {key: "same" for key in PROVENANCE_KEYS} | {"evaluation": "sampled"}


def runs(count, **values):
    return [BASE | values for _ in range(count)]


def test_two_sets_that_differ_in_two_factors_say_so():
    x = runs(3, precision="bf16", reward="shaped")
    y = runs(3, precision="fp32", reward="team")
    diffs = differences(x, y, factor={"reward"})
    assert diffs == {"precision": (["bf16"], ["fp32"])}
    note = confound_note("mappo", "ppo", "reward", diffs)
    assert "besides reward, precision (mappo: bf16; ppo: fp32) differ" in note and "association" in note


def test_sets_equal_but_for_the_factor_are_named_after_it():
    diffs = differences(runs(2, reward="shaped"), runs(2, reward="team"), factor={"reward"})
    assert diffs == {}
    assert confound_note("mappo_team", "mappo", "reward", diffs).startswith("*mappo_team against mappo:* nothing but")


def test_an_unknown_or_a_pooled_value_cannot_be_shown_equal():
    assert "torch_version" in differences(runs(1, torch_version=UNKNOWN), runs(1, torch_version=UNKNOWN))
    pooled = runs(1, precision="bf16") + runs(2, precision="fp32")  # seed 0 bf16, seeds 1-2 fp32, both sides
    assert differences(pooled, pooled)["precision"] == (["bf16", "fp32"], ["bf16", "fp32"])


def test_the_scripted_controller_is_compared_on_its_evaluation_mode_only():
    scripted = [{"evaluation": "mean action"}]
    assert differences(runs(2), scripted) == {"evaluation": (["sampled"], ["mean action"])}


def test_a_published_folder_without_provenance_reads_its_summaries_and_manifest(tmp_path):
    run = tmp_path / "results/runs/ppo/n2/seed0"
    run.mkdir(parents=True)
    (run / "train_summary.json").write_text(
        json.dumps({"arch": "ppo", "n": 2, "seed": 0, "budget": "paper", "config_hash": "abc", "git_commit": None})
    )
    manifest = {"commit": "0aa681c", "cpu_capability": "AVX2", "config_hash": "abc"}
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    provenance = read_provenance(tmp_path / "results/lake")
    row = provenance.row(0, named=True)
    assert (row["arch"], row["n"], row["seed"]) == ("ppo", 2, 0)
    assert row["commit"] == "0aa681c" and row["cpu_capability"] == "AVX2" and row["config_hash"] == "abc"
    assert row["reward"] == "team"  # before the reward was a setting, PPO learnt from r
    assert row["precision"] == UNKNOWN and row["code_hash"] == UNKNOWN

    episodes = pl.DataFrame({"arch": ["ppo", "scripted"], "n": [2, 2], "seed": [0, 0], "deterministic": [False, True]})
    assert run_records(provenance, episodes, "ppo")[0]["evaluation"] == "sampled"
    assert run_records(provenance, episodes, "scripted") == [{"evaluation": "mean action"}]


def test_a_recorded_provenance_is_kept_over_the_fallbacks():
    summary = {"arch": "mappo", "precision_effective": "fp32", "provenance": {"precision": "bf16", "reward": "team"}}
    recorded = from_summary(summary | {"config_hash": "h"}, {"cpu_capability": "AVX512", "config_hash": "h"})
    assert recorded["precision"] == "bf16" and recorded["reward"] == "team" and recorded["cpu_capability"] == "AVX512"


def test_the_schema_offers_every_factor_a_comparison_may_name():
    import yaml

    from softarm.rl.provenance import COMPARED_FACTORS
    from tests.rl.rl_helpers import ROOT

    schema = yaml.safe_load((ROOT / "workflow/schemas/config.schema.yaml").read_text())
    factor = schema["properties"]["study"]["properties"]["compare"]["properties"]["factor"]
    assert factor["enum"] == list(COMPARED_FACTORS)


def test_a_folders_config_counts_only_for_the_trainings_of_its_configuration():
    config = {"train": {"precision": "bf16"}, "env": {"observation": {"kind": "local", "neighbours": 0}}}
    manifest = {"config_hash": "abc"}
    own = from_summary({"arch": "mappo", "config_hash": "abc"}, manifest, config)
    assert own["precision"] == "bf16" and own["observation"] == "local k=0" and own["messages"] == "mean_field"
    added = from_summary({"arch": "mappo", "config_hash": "xyz"}, manifest | {"cpu_capability": "AVX2"}, config)
    assert added["precision"] == UNKNOWN and added["observation"] == UNKNOWN  # merged in from elsewhere
    assert added["cpu_capability"] == UNKNOWN
    auto = from_summary({"arch": "ppo", "config_hash": "abc"}, manifest, {"train": {"precision": "auto"}})
    assert auto["precision"] == UNKNOWN and auto["observation"] == "full"  # auto depends on the CPU


def test_unrecorded_keys_are_named_apart_and_one_known_commit_stands_for_the_code():
    x = runs(2, code_hash=UNKNOWN, torch_version=UNKNOWN, commit="fd5887d", reward="shaped")
    y = runs(2, code_hash=UNKNOWN, torch_version=UNKNOWN, commit="fd5887d", reward="team")
    diffs = differences(x, y)
    assert set(diffs) == {"torch_version", "reward"}
    note = confound_note("mappo", "ppo", "arch", diffs)
    assert "besides arch, reward (mappo: shaped; ppo: team) differ and torch not recorded*" in note
