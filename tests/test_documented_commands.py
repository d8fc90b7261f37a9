"""No documented command passes a YAML inside a published folder to Snakemake: a config file is
code to Snakemake (it evaluates a YTE template's expressions before the Snakefile runs, even with
``-n``), so the studies' commands take their overrides from ``workflow/overrides``."""

import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGES = sorted([ROOT / "README.md", *(ROOT / "docs").rglob("*.md"), *(ROOT / "workflow/overrides").glob("*.yaml")])
MANIFESTS = sorted((ROOT / "docs/results").rglob("manifest.json"))
OPTION = re.compile(r"--configfile((?:\s+[^\s-][^\s]*)+)")


def commands() -> list[tuple[str, str]]:
    """(where, text) of every documented command: the manifests' fields and the pages' lines."""
    found = []
    for path in MANIFESTS:
        manifest = json.loads(path.read_text())
        found += [(f"{path.relative_to(ROOT)} {key}", manifest[key] or "") for key in ("command", "regenerate")]
    for path in PAGES:
        text = re.sub(r"\\\n[#\s]*", " ", path.read_text())  # a command continued over lines, in a comment too
        found += [(str(path.relative_to(ROOT)), line) for line in text.splitlines() if "--configfile" in line]
    return found


def config_files(command: str) -> list[str]:
    """The paths that follow each ``--configfile`` of ``command`` (up to the next option or comment)."""
    paths = []
    for match in OPTION.finditer(command):
        for token in match.group(1).split():
            if token.startswith("#"):
                break
            paths.append(token.strip("`'\"").removeprefix("$PWD/"))
    return paths


def test_every_command_is_found():
    found = dict(commands())
    assert "docs/results/workspace_longer/manifest.json regenerate" in found
    assert config_files(found["docs/results/workspace_longer/manifest.json regenerate"]) == [
        "config.yaml",
        "workflow/overrides/workspace.yaml",
        "workflow/overrides/workspace_longer.yaml",
    ]
    assert config_files("snakemake --configfile config.yaml docs/results/x/a.yaml  # a.yaml: ...") == [
        "config.yaml",
        "docs/results/x/a.yaml",
    ]


def inside_docs(path: str) -> bool:
    return (ROOT / path).resolve().is_relative_to(ROOT / "docs")


def test_no_command_passes_a_yaml_of_a_published_folder():
    assert inside_docs("docs/results/paper_budget/../x.yaml") and not inside_docs("workflow/overrides/paper.yaml")
    passed = [f"{where}: --configfile {path}" for where, command in commands() for path in config_files(command)]
    assert len(passed) > 40  # every manifest and page that names one
    assert not [line for line in passed if inside_docs(line.rsplit(" ", 1)[1])], "use workflow/overrides"
