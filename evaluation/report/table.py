"""A report table and its renderings (CSV, Markdown, LaTeX), written atomically."""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

from surrogates.atomic import atomic_write_text


@dataclass
class Table:
    title: str
    columns: list[str]
    rows: list[list] = field(default_factory=list)

    def _fmt(self, v) -> str:
        if isinstance(v, float):
            if math.isnan(v):
                return "n/a"
            return f"{v:.4g}"
        return str(v)

    def to_csv(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow(self.columns)
        for r in self.rows:
            w.writerow([self._fmt(v) for v in r])
        return buf.getvalue()

    def to_markdown(self) -> str:
        lines = [f"**{self.title}**", "", "| " + " | ".join(self.columns) + " |", "|" + "---|" * len(self.columns)]
        lines += ["| " + " | ".join(self._fmt(v) for v in r) + " |" for r in self.rows]
        return "\n".join(lines) + "\n"

    def to_latex(self) -> str:
        esc = lambda s: str(s).replace("%", r"\%").replace("_", r"\_").replace("±", r"$\pm$")  # noqa: E731
        head = " & ".join(esc(c) for c in self.columns) + r" \\"
        body = "\n".join(" & ".join(esc(self._fmt(v)) for v in r) + r" \\" for r in self.rows)
        return (
            "\\begin{table}[!ht]\n\\centering\\small\n\\begin{tabular}{"
            + "l" * len(self.columns)
            + "}\n\\toprule\n"
            + head
            + "\n\\midrule\n"
            + body
            + "\n\\bottomrule\n\\end{tabular}\n\\caption{"
            + esc(self.title)
            + "}\n\\end{table}\n"
        )

    def write(self, folder: Path, stem: str) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        for ext, text in (("csv", self.to_csv()), ("md", self.to_markdown()), ("tex", self.to_latex())):
            atomic_write_text(folder / f"{stem}.{ext}", text)


def write_rows_csv(rows: list[dict], path: Path) -> None:
    """``rows`` as CSV at ``path`` (atomically); the columns are every row's keys in first-seen
    order, a key a row lacks left empty."""
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(dict.fromkeys(k for r in rows for k in r)))
    w.writeheader()
    w.writerows(rows)
    atomic_write_text(path, buf.getvalue())
