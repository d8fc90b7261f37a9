"""Writing the report's tables: CSV, Markdown, and the paper's layout in Markdown and LaTeX."""

from __future__ import annotations

import csv
import io
import itertools
from collections.abc import Callable, Sequence
from pathlib import Path

from softarm.atomic import write_text
from softarm.report.labels import SCENARIOS


def write_csv(path: Path, rows: list[dict], fields: Sequence[str]) -> Path:
    """``rows`` as CSV with the columns ``fields`` (other keys of a row are left out)."""
    buffer = io.StringIO(newline="")
    writer = csv.DictWriter(buffer, fieldnames=list(fields), extrasaction="ignore")
    writer.writeheader()
    writer.writerows(rows)
    return write_text(path, buffer.getvalue())


def markdown_table(caption: str, header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """The lines of a bold-captioned Markdown table (no trailing newline)."""
    return [
        caption,
        "",
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
        *("| " + " | ".join(row) + " |" for row in rows),
    ]


def interval(low: float | None, high: float | None, fmt: Callable[[float], str]) -> str:
    """`` [low, high]`` in ``fmt``; nothing where the interval is None (one training: no spread)."""
    return "" if low is None or high is None else f" [{fmt(low)}, {fmt(high)}]"


def write_paper_markdown(
    path: Path, title: str, columns: list[tuple[str, int]], body: list[list[str]], caption: str = ""
) -> Path:
    """A table in the paper's layout: Metric, Policy, then one column per (scenario, n)."""
    header = ["Metric", "Policy"] + [f"{SCENARIOS[s].title} n={n}" for s, n in columns]
    return write_text(path, "\n".join(markdown_table(f"**{title}** {caption}".rstrip(), header, body)) + "\n")


def _tex_escape(text: str) -> str:
    return text.replace("%", r"\%").replace("±", r"$\pm$").replace("–", "--")


def write_paper_latex(path: Path, caption: str, columns: list[tuple[str, int]], body: list[list[str]]) -> Path:
    """The same table as the paper's LaTeX: a multirow block per metric, a column group per scenario."""
    scenarios = list(dict.fromkeys(s for s, _ in columns))
    spec = "|c|c|" + "|".join("c" * sum(1 for s, _ in columns if s == sc) for sc in scenarios) + "|"
    lines = [
        r"\begin{table*}[ht]",
        r"\centering",
        rf"\caption{{{caption}}}",
        r"\resizebox{\textwidth}{!}{",
        rf"\begin{{tabular}}{{{spec}}}",
        r"\hline",
        r"\multirow{2}{*}{\textbf{Metric}} & \multirow{2}{*}{\textbf{Policy}} & "
        + " & ".join(
            rf"\multicolumn{{{sum(1 for s, _ in columns if s == sc)}}}{{c|}}{{\textbf{{{SCENARIOS[sc].title} ($n$)}}}}"
            for sc in scenarios
        )
        + r" \\",
        " & & " + " & ".join(rf"\textbf{{{n}}}" for _, n in columns) + r" \\ \hline",
    ]
    for _, group in itertools.groupby(body, key=lambda row: row[0]):  # one block per metric, a row per arch
        group = list(group)
        for j, row in enumerate(group):
            label = rf"\multirow{{{len(group)}}}{{*}}{{\textbf{{{_tex_escape(row[0])}}}}}" if j == 0 else ""
            end = r" \\ \hline" if j == len(group) - 1 else r" \\"
            lines.append(label + " & " + " & ".join(_tex_escape(c) for c in row[1:]) + end)
    lines += [r"\end{tabular}", "}", r"\end{table*}"]
    return write_text(path, "\n".join(lines) + "\n")
