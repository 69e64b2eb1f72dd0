"""Rules of the tree a new maintainer relies on: small modules, and no code outside tests/
that needs the test suite to run."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SKIP = {".venv", "outputs", "multirun", ".git", "data", "build"}
MAX_LINES = 350


def _python_files():
    for p in ROOT.rglob("*.py"):
        rel = p.relative_to(ROOT)
        if not SKIP.intersection(rel.parts):
            yield rel


def test_no_module_is_over_350_lines():
    long = {str(p): n for p in _python_files() if (n := len((ROOT / p).read_text().splitlines())) > MAX_LINES}
    assert not long, f"modules over {MAX_LINES} lines: {long}"


def test_no_code_outside_tests_imports_the_test_suite():
    offenders = []
    for p in _python_files():
        if p.parts[0] == "tests":
            continue
        for node in ast.walk(ast.parse((ROOT / p).read_text())):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else ([node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else [])
            )
            if any(n == "tests" or n.startswith("tests.") for n in names):
                offenders.append(str(p))
    assert not offenders, f"import the tests package: {sorted(set(offenders))}"


def test_the_rules_see_what_they_check(tmp_path):
    # the walk covers every package and the top-level scripts, so a rule cannot pass by seeing nothing
    seen = {p.parts[0] for p in _python_files()}
    assert {"surrogates", "planning", "evaluation", "benchmarks", "studies", "tests", "train.py", "evaluate.py"} <= seen


def test_the_networks_are_plain_torch():
    """The CPU kernels are swapped in at build time (surrogates.cpu_kernels.install): no network
    module imports them, or numba."""
    offenders = []
    for p in (ROOT / "surrogates" / "networks").rglob("*.py"):
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.ImportFrom):
                name = ("." * node.level) + (node.module or "")
            elif isinstance(node, ast.Import):
                name = ",".join(a.name for a in node.names)
            else:
                continue
            if "cpu_kernels" in name or "numba" in name:
                offenders.append(f"{p.name}: {name}")
    assert not offenders, offenders


def _library_attribute_assignments(tree: ast.AST) -> list[str]:
    """``alias.attr = ...`` where ``alias`` names a module of evaluation/ imported in that file: a
    patch of the evaluation from outside it (the benchmarks' timed switches of planning constants
    are theirs to make and restore)."""
    packages = ("evaluation",)
    aliases = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            aliases |= {a.asname or a.name.split(".")[0] for a in node.names if a.name.split(".")[0] in packages}
        elif isinstance(node, ast.ImportFrom) and not node.level and (node.module or "").split(".")[0] in packages:
            aliases |= {a.asname or a.name for a in node.names}
    found = []
    for node in ast.walk(tree):
        targets = (
            node.targets
            if isinstance(node, ast.Assign)
            else [node.target]
            if isinstance(node, (ast.AugAssign, ast.AnnAssign))
            else []
        )
        for t in targets:
            base = t
            while isinstance(base, ast.Attribute):
                base = base.value
            if isinstance(t, ast.Attribute) and isinstance(base, ast.Name) and base.id in aliases:
                found.append(f"line {t.lineno}: {ast.unparse(t)}")
    return found


def test_studies_and_scripts_add_rows_by_argument_not_by_patching_the_library():
    offenders = {}
    for p in _python_files():
        if p.parts[0] in ("tests", "evaluation"):
            continue
        if hits := _library_attribute_assignments(ast.parse((ROOT / p).read_text())):
            offenders[str(p)] = hits
    assert not offenders, (
        f"assign to a library module's attribute (pass rows to evaluate(cfg, extra_rows=...)): {offenders}"
    )
    # the rule sees the shape it forbids
    assert _library_attribute_assignments(ast.parse("import evaluation.run as run\nrun.checkpoint_sources = 1\n"))


def test_the_evaluation_reads_as_a_short_recipe():
    """evaluate(cfg)'s body stays a recipe (<= 40 lines, helpers beside it) and reads its options
    from EvalOptions, never from cfg.eval with a default restated (`ev.get(key, default)`)."""
    tree = ast.parse((ROOT / "evaluation" / "run.py").read_text())
    body = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "_evaluate")
    assert body.end_lineno - body.lineno + 1 <= 40
    offenders = [str(p) for p in (ROOT / "evaluation").rglob("*.py") if "ev.get(" in p.read_text()]
    assert not offenders, offenders
