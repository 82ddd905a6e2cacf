"""Tables as text: Markdown (README, issues) and LaTeX with booktabs (papers).

Both take the same header and rows of already formatted cells, so the two cannot disagree;
:func:`pm` formats a mean and a seed std the same way for both.
"""

from __future__ import annotations

import math

_LATEX_SPECIAL = {"&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_", "{": r"\{", "}": r"\}",
                  "~": r"\textasciitilde{}", "^": r"\textasciicircum{}", "\\": r"\textbackslash{}"}
PM = "±"


def pm(mean: float, std: float, scale: float = 1.0, digits: int = 1) -> str:
    """"93.2 ± 1.0"; the std is left out where it is undefined (one seed); "–" for no value."""
    if mean is None or not math.isfinite(mean):
        return "–"
    text = f"{mean * scale:.{digits}f}"
    if std is not None and math.isfinite(std):
        text += f" {PM} {std * scale:.{digits}f}"
    return text


def markdown(header: list[str], rows: list[list[str]], align: list[str] | None = None) -> str:
    align = align or ["l"] * len(header)
    rule = ["---" if a == "l" else "---:" for a in align]
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join(rule) + " |"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def latex_escape(text: str) -> str:
    out = "".join(_LATEX_SPECIAL.get(ch, ch) for ch in text)
    return out.replace(PM, r"$\pm$").replace("–", "--")


def latex(header: list[str], rows: list[list[str]], align: list[str] | None = None, group_col: int | None = 0,
          caption: str | None = None) -> str:
    """A booktabs tabular; a \\midrule separates the groups of ``group_col`` (shown once each)."""
    align = align or ["l"] * len(header)
    lines = []
    if caption:
        lines.append(f"% {caption}")
    lines += [r"\begin{tabular}{" + "".join(align) + "}", r"\toprule",
              " & ".join(latex_escape(h) for h in header) + r" \\", r"\midrule"]
    previous = None
    for r in rows:
        cells = [latex_escape(c) for c in r]
        if group_col is not None:
            if previous is not None and r[group_col] != previous:
                lines.append(r"\midrule")
            if r[group_col] == previous:
                cells[group_col] = ""
            previous = r[group_col]
        lines.append(" & ".join(cells) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines) + "\n"
