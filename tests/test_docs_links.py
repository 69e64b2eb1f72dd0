"""The documentation's files: every relative link points at a file that exists, every results
file is named by some doc (by name or by a glob such as `rans66shear_128_test_*`), and the
findings index stays an index."""

import fnmatch
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _docs() -> list[Path]:
    return [
        ROOT / "README.md",
        *sorted((ROOT / "docs").rglob("*.md")),
        *sorted((ROOT / "checkpoints").rglob("*.md")),
        *sorted((ROOT / "datasets").rglob("*.md")),
    ]


def _expand(pattern: str) -> list[str]:
    m = re.search(r"\{([^{}]*)\}", pattern)
    if not m:
        return [pattern]
    return [x for alt in m.group(1).split(",") for x in _expand(pattern[: m.start()] + alt + pattern[m.end() :])]


def test_every_relative_link_in_the_docs_exists():
    broken = []
    for doc in _docs():
        for target in re.findall(r"\]\(([^)\s#]+)(?:#[^)]*)?\)", doc.read_text()):
            if not re.match(r"^(https?:|mailto:)", target) and not (doc.parent / target).exists():
                broken.append(f"{doc.relative_to(ROOT)} -> {target}")
    assert not broken, broken


def test_every_results_file_is_named_by_a_doc():
    text = "\n".join(d.read_text() for d in _docs())
    names = {
        x.rstrip(".,)").split("/")[-1] for tok in re.findall(r"[A-Za-z0-9_.*{}\-\[\],/]+", text) for x in _expand(tok)
    }
    names = {n for n in names if len(n) > 4}
    files = sorted(p.name for p in (ROOT / "docs" / "results").rglob("*") if p.is_file())
    unnamed = [f for f in files if f not in names and not any("*" in n and fnmatch.fnmatch(f, n) for n in names)]
    assert not unnamed, f"results files no doc names: {unnamed}"


def test_results_live_in_one_folder_per_study():
    """docs/results/<study>/<file>: a dated study of docs/findings/ or a topic doc of docs/."""
    results = ROOT / "docs" / "results"
    loose = sorted(p.name for p in results.iterdir() if p.is_file())
    assert not loose, f"results files outside a study folder: {loose}"
    homes = {p.stem for p in (ROOT / "docs" / "findings").glob("*.md")} | {p.stem for p in (ROOT / "docs").glob("*.md")}
    strays = sorted(p.name for p in results.iterdir() if p.is_dir() and p.name not in homes)
    assert not strays, f"results folders named after no study or doc: {strays}"


def test_the_findings_index_is_short_and_links_every_study():
    index = (ROOT / "docs" / "findings.md").read_text()
    assert len(index.splitlines()) <= 80
    studies = sorted(p.name for p in (ROOT / "docs" / "findings").glob("*.md"))
    assert studies and all(f"(findings/{s})" in index for s in studies)
