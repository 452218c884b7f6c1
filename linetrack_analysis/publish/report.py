"""Presentation: the verification report in Markdown and JSON.

``make report`` calls :func:`write_verification`, which writes
``verification.md`` and ``verification.json`` atomically (a failed run
leaves the previous files in place). It implements no equation; it renders
the verdicts on Eqs. (1)-(16) from :mod:`.verification`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ..files import atomic_write
from ..paper.verification import VerificationReport, verify

__all__ = ["render_markdown", "write_verification"]


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def render_markdown(report: VerificationReport) -> str:
    """The verification as a Markdown document.

    Parameters
    ----------
    report : VerificationReport
        From :func:`linetrack_analysis.paper.verification.verify`.

    Returns
    -------
    str
        A table of Eqs. (1)-(16) with verdicts, then Kurashiki's Eq. (7),
        the camera conventions, the assumptions and the consistency checks.
    """
    from ..paper import forms as paper

    data: dict[str, Any] = report.to_json()
    lines = [
        "# Verification of Eqs. (1)-(16)",
        "",
        "Each equation as printed in the paper, against the form derived with sympy from the",
        "camera's projection geometry and the unicycle model (`linetrack check`).",
        "",
        "| Eq. | verdict | printed | derived | note |",
        "|---|---|---|---|---|",
    ]
    for comp in report.comparisons:
        latex = paper.printed(comp.id).latex
        lines.append(
            f"| ({comp.id}) | **{comp.verdict}** | ${_cell(latex)}$ | "
            f"`{_cell(data['equations'][int(comp.id) - 1]['derived'])}` | {_cell(comp.note)} |"
        )
    k = data["findings"]["kurashiki"]
    eq7 = next(c for c in report.comparisons if c.id == "7")
    lines += [
        "",
        "## Kurashiki's sign expression, Eq. (7)",
        "",
        f"- Eq. (7) agrees with Eq. (5) only where `{k['eq7_agrees_when']}`; it differs where "
        f"`{k['eq7_differs_when']}`.",
        f"- The sign that makes a formula of the form (7) right everywhere: `{k['correct_sign_factor']}`.",
        f"- Counterexample (the paper's Fig. 2 case, c1 > 0, c3 < 0): `{json.dumps(eq7.counterexample)}`.",
        "- Eq. (5) is recovered from Eq. (7) under the case split on the sign of c1:",
    ]
    for case, expr in k["recovery_case_split"].items():
        lines.append(f"  - {case}: y = `{expr}`")
    lines += ["- Under each camera convention with a valid line image, Eq. (7) agrees where:"]
    for row in k["eq7_per_convention"]:
        lines.append(f"  - {row['convention']}: `{row['agrees_when']}`")
    lines += [
        "",
        "## Camera conventions",
        "",
        "| image axes | c1 | c3 | Eq. (3) | Eq. (5) |",
        "|---|---|---|---|---|",
    ]
    for row in data["findings"]["camera_conventions"]:
        if not row["line_valid"]:
            mark3 = mark5 = "line parallel to v at theta = 0"
        else:
            mark3 = "yes" if row["reproduces_eq3"] else "no"
            mark5 = "yes" if row["reproduces_eq5"] else "no"
        lines.append(f"| {row['convention']} | `{row['c1']}` | `{row['c3']}` | {mark3} | {mark5} |")
    lines += ["", "## Assumptions of the convergence argument", ""]
    for a in data["findings"]["assumptions"]:
        lines.append(f"- **{a['name']}**: {a['statement']}. {a['why']}")
    lines += [
        f"- Along any closed-loop trajectory |theta(t)| <= `{data['findings']['heading_bound']}` "
        f"and |y(t)| <= `{data['findings']['lateral_bound']}`, with V = V(0).",
        "",
        "## Consistency checks",
        "",
    ]
    for chk in report.checks:
        lines.append(f"- [{'x' if chk.ok else ' '}] {chk.name}")
    lines += ["", f"Consistent: **{report.consistent}**", ""]
    return "\n".join(lines)


def write_verification(out_dir: Path, report: VerificationReport | None = None) -> list[Path]:
    """Write ``verification.md`` and ``verification.json`` into ``out_dir``.

    Parameters
    ----------
    out_dir : pathlib.Path
        The folder (created if missing).
    report : VerificationReport, optional
        Defaults to a fresh :func:`verify`.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    report = report or verify()
    out_dir.mkdir(parents=True, exist_ok=True)
    md, js = out_dir / "verification.md", out_dir / "verification.json"
    atomic_write(js, json.dumps(report.to_json(), indent=2) + "\n")
    atomic_write(md, render_markdown(report))
    return [md, js]
