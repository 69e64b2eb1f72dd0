"""Report folders swapped in whole, by several writers at once (issue 40, defect 9)."""

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

WRITER = """
import sys
from surrogates.atomic import staged_folder
final, tag, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
for i in range(n):
    with staged_folder(final) as stage:
        (stage / "a.txt").write_text(f"{tag}-{i}")
        (stage / "b.txt").write_text(f"{tag}-{i}")
"""


@pytest.mark.slow  # subprocesses or a model load: seconds each on 2 cores
def test_concurrent_writers_never_fail_and_leave_no_stage_folders(tmp_path):
    final = tmp_path / "report" / "patchgan"
    procs = [subprocess.Popen([sys.executable, "-c", WRITER, str(final), f"w{k}", "60"], cwd=REPO,
                              stderr=subprocess.PIPE, text=True) for k in range(4)]
    errs = [p.communicate(timeout=300)[1] for p in procs]
    assert all(p.returncode == 0 for p in procs), errs
    a, b = (final / "a.txt").read_text(), (final / "b.txt").read_text()
    assert a == b and a.endswith("-59")  # one writer's whole folder, never a mix
    left = sorted(p.name for p in final.parent.iterdir() if p.name != final.name)
    assert left == [], left


def test_a_symlinked_report_folder_is_replaced_without_leftovers(tmp_path):
    from surrogates.atomic import staged_folder

    target = tmp_path / "elsewhere"
    target.mkdir()
    (target / "keep.txt").write_text("mine")
    final = tmp_path / "report" / "patchgan"
    final.parent.mkdir()
    final.symlink_to(target)
    with staged_folder(final) as stage:
        (stage / "a.txt").write_text("new")
    assert (final / "a.txt").read_text() == "new" and not final.is_symlink()
    assert (target / "keep.txt").read_text() == "mine"  # the link's target is never deleted
    assert sorted(p.name for p in final.parent.iterdir()) == ["patchgan"]
