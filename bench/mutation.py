"""Mutation run: how many small deliberate breakages of a module do its tests notice?

    xvfb-run -a .venv/bin/python bench/mutation.py [--module sdfcore/csvio.py ...]
        [--sample N] [--seed S] [--budget SECONDS] [--timeout SECONDS] [--survivors FILE]

No external tool. Each module is parsed (ast) and every site of these simple mutations listed:
comparison flipped at its boundary (< to <=, ...) and negated (< to >=, == to !=, in to not in),
arithmetic swapped (+ -, * /, ** to *, % to *, // to /), a unary minus or `not` dropped, `and`
and `or` swapped, True and False swapped, a number changed (an int n to n + 1, a float x to
1.5 x, 0.0 to 1.0), min and max swapped (builtins, torch.minimum/maximum, torch.clamp's min=
and max=, .min()/.max()), a `raise` replaced by `pass`. Docstrings, strings and the module's
`__main__` block are left alone. With --sample N, N sites per module are drawn with --seed.

Each mutant is the module's source with one site changed (ast.unparse of the changed tree),
written into a throwaway copy of the repository (never the working tree); the tests that cover
the module run there (`pytest -x -q`, in a child forked from a process that has already
imported torch, numpy, pytest and hypothesis, so a mutant costs its tests, not the imports). A
mutant is killed when the tests fail (or error, or pass the timeout), survived when they pass.
For sdfcore/sdf_torch.py only the tests of the primitives whose function reaches the mutated
function (its call graph inside the module) run, selected by their test ids.

It prints a table per module (mutants, killed, survived, share killed, seconds) with the
machine named, and the survivors (line, what changed); --survivors writes them as Markdown.
Run it niced on a shared machine; it is a bench, not part of CI. A budget stops it early (the
table then says how many were run).
"""
from __future__ import annotations

import argparse
import ast
import json
import os
import platform
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# the tests that cover each module (paths and pytest options, run from the copy's root)
COVERING = {
    "sdfcore/ops_torch.py": ["tests/test_parity.py::test_operation_glsl_matches_torch",
                             "tests/test_parity.py::test_mixed_chain_glsl_matches_torch",
                             "tests/test_parity.py::test_gradients_reach_every_parameter_and_are_finite",
                             "tests/test_evaluate.py"],
    "sdfcore/csvio.py": ["tests/test_csv.py", "tests/test_cli.py"],
    "sdfcore/sdf_torch.py": ["tests/test_parity.py", "tests/test_exact_geometry.py",
                             "tests/test_primitives.py"],
    "sdfcore/scene.py": ["tests/test_scene.py", "tests/test_csv.py", "tests/test_evaluate.py", "tests/test_primitives.py",
                         "--deselect", "tests/test_primitives.py::test_renders_with_defaults_under_default_camera",
                         "tests/test_culling.py", "tests/test_cli.py"],
    "sdfcore/mesh/": ["tests/test_mesh.py", "tests/test_mesh_extract.py", "tests/test_mesh_io.py"],
}
DEFAULT_MODULES = ("sdfcore/ops_torch.py", "sdfcore/csvio.py", "sdfcore/sdf_torch.py")

COMPARE_SWAPS = {ast.Lt: (ast.LtE, ast.GtE), ast.LtE: (ast.Lt, ast.Gt), ast.Gt: (ast.GtE, ast.LtE),
                 ast.GtE: (ast.Gt, ast.Lt), ast.Eq: (ast.NotEq,), ast.NotEq: (ast.Eq,),
                 ast.In: (ast.NotIn,), ast.NotIn: (ast.In,), ast.Is: (ast.IsNot,), ast.IsNot: (ast.Is,)}
BINOP_SWAPS = {ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult,
               ast.Pow: ast.Mult, ast.Mod: ast.Mult, ast.FloorDiv: ast.Div}
NAME_SWAPS = {"min": "max", "max": "min", "minimum": "maximum", "maximum": "minimum",
              "amin": "amax", "amax": "amin"}
SYMBOL = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==", ast.NotEq: "!=",
          ast.In: "in", ast.NotIn: "not in", ast.Is: "is", ast.IsNot: "is not", ast.Add: "+",
          ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**", ast.Mod: "%", ast.FloorDiv: "//"}


@dataclass
class Site:
    module: str
    node: int            # index of the node in ast.walk order
    line: int
    function: str        # enclosing function ('' at module level)
    what: str            # human description
    kind: str


def _docstring_nodes(tree) -> set[int]:
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                out.add(id(body[0].value))
    return out


def _main_block(tree) -> set[int]:
    out = set()
    for node in tree.body:
        if (isinstance(node, ast.If) and isinstance(node.test, ast.Compare)
                and isinstance(node.test.left, ast.Name) and node.test.left.id == "__name__"):
            out |= {id(n) for n in ast.walk(node)}
    return out


def _parents(tree) -> dict[int, ast.AST]:
    return {id(c): p for p in ast.walk(tree) for c in ast.iter_child_nodes(p)}


def _enclosing_function(node, parents) -> str:
    while id(node) in parents:
        node = parents[id(node)]
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            return node.name
    return ""


def sites(module: str, source: str) -> list[Site]:
    tree = ast.parse(source)
    skip = _docstring_nodes(tree) | _main_block(tree)
    parents = _parents(tree)
    out = []
    for k, node in enumerate(ast.walk(tree)):
        if id(node) in skip:
            continue
        fn = _enclosing_function(node, parents)
        line = getattr(node, "lineno", 0)

        def add(what, kind, sub=None):
            out.append(Site(module, k, line, fn, what, kind + ("" if sub is None else f":{sub}")))

        if isinstance(node, ast.Compare):
            for j, op in enumerate(node.ops):
                for m, new in enumerate(COMPARE_SWAPS.get(type(op), ())):
                    add(f"{SYMBOL[type(op)]} -> {SYMBOL[new]}", "compare", f"{j}:{m}")
        elif isinstance(node, ast.BinOp) and type(node.op) in BINOP_SWAPS:
            add(f"{SYMBOL[type(node.op)]} -> {SYMBOL[BINOP_SWAPS[type(node.op)]]}", "binop")
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.Not)):
            add("unary " + ("-" if isinstance(node.op, ast.USub) else "not") + " dropped", "unary")
        elif isinstance(node, ast.BoolOp):
            add("and -> or" if isinstance(node.op, ast.And) else "or -> and", "boolop")
        elif isinstance(node, ast.Constant) and isinstance(node.value, bool):
            add(f"{node.value} -> {not node.value}", "bool")
        elif isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
            add(f"{node.value!r} -> {_new_number(node.value)!r}", "number")
        elif isinstance(node, ast.Name) and node.id in NAME_SWAPS and isinstance(parents.get(id(node)), ast.Call):
            add(f"{node.id} -> {NAME_SWAPS[node.id]}", "name")
        elif isinstance(node, ast.Attribute) and node.attr in NAME_SWAPS:
            add(f".{node.attr} -> .{NAME_SWAPS[node.attr]}", "attr")
        elif isinstance(node, ast.keyword) and node.arg in ("min", "max"):
            add(f"{node.arg}= -> {NAME_SWAPS[node.arg]}=", "keyword")
        elif isinstance(node, ast.Raise):
            add("raise -> pass", "raise")
    return out


def _new_number(v):
    if isinstance(v, int):
        return v + 1
    return 1.0 if v == 0.0 else v * 1.5


def mutate(source: str, site: Site) -> str:
    tree = ast.parse(source)
    nodes = list(ast.walk(tree))
    node = nodes[site.node]
    parents = _parents(tree)
    kind, _, sub = site.kind.partition(":")
    if kind == "compare":
        j, m = (int(v) for v in sub.split(":"))
        node.ops[j] = COMPARE_SWAPS[type(node.ops[j])][m]()
    elif kind == "binop":
        node.op = BINOP_SWAPS[type(node.op)]()
    elif kind == "unary":
        _replace(parents[id(node)], node, node.operand)
    elif kind == "boolop":
        node.op = ast.Or() if isinstance(node.op, ast.And) else ast.And()
    elif kind == "bool":
        node.value = not node.value
    elif kind == "number":
        node.value = _new_number(node.value)
    elif kind == "name":
        node.id = NAME_SWAPS[node.id]
    elif kind == "attr":
        node.attr = NAME_SWAPS[node.attr]
    elif kind == "keyword":
        node.arg = NAME_SWAPS[node.arg]
    elif kind == "raise":
        _replace(parents[id(node)], node, ast.Pass())
    return ast.unparse(ast.fix_missing_locations(tree)) + "\n"


def _replace(parent, old, new) -> None:
    for field, value in ast.iter_fields(parent):
        if value is old:
            setattr(parent, field, new)
            return
        if isinstance(value, list):
            for i, v in enumerate(value):
                if v is old:
                    value[i] = new
                    return
    raise ValueError("node not found in its parent")


# --- sdf_torch: the primitives a function reaches ------------------------------------------

def call_graph(source: str) -> dict[str, set[str]]:
    tree = ast.parse(source)
    defs = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
    calls = {name: {c.func.id for c in ast.walk(fn) if isinstance(c, ast.Call)
                    and isinstance(c.func, ast.Name) and c.func.id in defs} for name, fn in defs.items()}

    def reach(name, seen):
        for callee in calls.get(name, ()):
            if callee not in seen:
                seen.add(callee)
                reach(callee, seen)
        return seen
    return {name: reach(name, {name}) for name in defs}


def primitive_table() -> list[tuple[int, str, str]]:
    """(index, name, torch function) of every primitive, read in a subprocess: this process must
    not import sdfcore, or the forked test runs would see its unmutated modules."""
    code = ("import json; from sdfcore import primitives as p; "
            "print(json.dumps([(q.index, q.name, q.fn) for q in p.PRIMITIVES]))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    return [tuple(r) for r in json.loads(out.stdout)]


def primitive_filter(function: str, source: str, table) -> str | None:
    """A pytest -k expression selecting the test ids of primitives whose function reaches
    `function`, or None when every test should run (module-level code)."""
    graph = call_graph(source)
    hit = [(i, name) for i, name, fn in table if function in graph.get(fn, ())]
    if not function or not hit:
        return None
    return " or ".join(f"{i}-{name}" for i, name in hit)


# --- running -------------------------------------------------------------------------------

def copy_tree(dest: Path) -> None:
    """The working tree without .git, .venv and caches, into dest."""
    skip = {".git", ".venv", "__pycache__", ".hypothesis", ".pytest_cache", "out", ".gl", ".whl"}
    for item in ROOT.iterdir():
        if item.name in skip:
            continue
        if item.is_dir():
            shutil.copytree(item, dest / item.name, ignore=shutil.ignore_patterns(*skip))
        else:
            shutil.copy2(item, dest / item.name)


def run_tests(copy: Path, args: list[str], timeout: float) -> tuple[str, float]:
    """'killed' (tests failed or errored), 'survived', 'timeout' or 'none' (nothing collected)."""
    start = time.perf_counter()
    pid = os.fork()
    if pid == 0:                                    # the child: fresh project imports
        try:
            os.chdir(copy)
            sys.path.insert(0, str(copy))
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 1)
            os.dup2(devnull, 2)
            import pytest
            code = pytest.main(["-x", "-q", "-p", "no:cacheprovider", *args])
        except BaseException:
            code = 3
        os._exit(int(code))
    deadline = start + timeout
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        if time.perf_counter() > deadline:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            return "timeout", time.perf_counter() - start
        time.sleep(0.05)
    code = os.waitstatus_to_exitcode(status)
    outcome = {0: "survived", 5: "none"}.get(code, "killed")
    return outcome, time.perf_counter() - start


def module_files(module: str) -> list[str]:
    path = ROOT / module
    if path.is_dir():
        return sorted(str(p.relative_to(ROOT)) for p in path.glob("*.py") if p.name != "__init__.py")
    return [module]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--module", action="append", help=f"module or package (default {', '.join(DEFAULT_MODULES)})")
    ap.add_argument("--sample", type=int, action="append",
                    help="sites drawn per module, in --module order (0 or absent: all)")
    ap.add_argument("--seed", type=int, default=16)
    ap.add_argument("--budget", type=float, default=3600.0, help="seconds for the whole run")
    ap.add_argument("--timeout", type=float, default=180.0, help="seconds per mutant")
    ap.add_argument("--survivors", help="write the survivors as Markdown here")
    ap.add_argument("--list", action="store_true", help="only count the sites")
    args = ap.parse_args(argv)
    modules = args.module or list(DEFAULT_MODULES)
    samples = (args.sample or []) + [0] * len(modules)

    sys.dont_write_bytecode = True              # a mutant of the same size in the same second
    os.environ["PYTHONDONTWRITEBYTECODE"] = "1"  # must not load the previous one's bytecode
    os.environ.setdefault("MESA_SHADER_CACHE_DISABLE", "false")
    import numpy, torch, pytest, hypothesis     # noqa: F401,E401  (imported once, before the forks)

    plans = []
    for module, n in zip(modules, samples):
        covering = COVERING.get(module) or COVERING.get(str(Path(module).parent) + "/")
        if covering is None:
            raise SystemExit(f"no covering tests known for {module}; add it to COVERING")
        found = []
        for f in module_files(module):
            found += sites(f, (ROOT / f).read_text())
        chosen = sorted(random.Random(args.seed).sample(found, n), key=lambda s: (s.module, s.line)) \
            if 0 < n < len(found) else found
        plans.append((module, covering, found, chosen))
        print(f"{module}: {len(found)} sites, running {len(chosen)}", flush=True)
    if args.list:
        return 0

    machine = (f"{platform.node()}: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
               f"load {os.getloadavg()[0]:.1f}, Python {platform.python_version()}, torch {torch.__version__}")
    table = primitive_table() if any(m == "sdfcore/sdf_torch.py" for m in modules) else []
    t0 = time.perf_counter()
    rows, survivors = [], []
    with tempfile.TemporaryDirectory(prefix="sdfnet-mutation-") as tmp:
        copy = Path(tmp)
        copy_tree(copy)
        for module, covering, found, chosen in plans:
            counts = {"killed": 0, "survived": 0, "timeout": 0, "none": 0}
            started = time.perf_counter()
            # the baseline: every file of the module as ast.unparse writes it, unchanged otherwise
            # (a mutant differs from it in the one site only)
            for f in module_files(module):
                (copy / f).write_text(ast.unparse(ast.parse((ROOT / f).read_text())) + "\n")
            baseline, base_s = run_tests(copy, covering, args.timeout * 3)
            for f in module_files(module):
                shutil.copy2(ROOT / f, copy / f)
            if baseline != "survived":
                raise SystemExit(f"{module}: the covering tests do not pass unmutated ({baseline})")
            print(f"  baseline: the covering tests pass in {base_s:.1f} s", flush=True)
            for site in chosen:
                if time.perf_counter() - t0 > args.budget:
                    break
                original = (copy / site.module).read_text()
                test_args = list(covering)
                if site.module == "sdfcore/sdf_torch.py":
                    sel = primitive_filter(site.function, original, table)
                    if sel is not None:
                        test_args = list(covering) + ["-k", sel]
                try:
                    (copy / site.module).write_text(mutate(original, site))
                    outcome, secs = run_tests(copy, test_args, min(args.timeout, 10 * base_s + 30))
                finally:
                    (copy / site.module).write_text(original)
                counts[outcome] += 1
                if outcome in ("survived", "none"):
                    survivors.append((site, outcome))
                print(f"  {site.module}:{site.line} {site.function or '<module>'}: {site.what}: {outcome} ({secs:.1f} s)",
                      flush=True)
            ran = sum(counts.values())
            rows.append((module, len(found), ran, counts, time.perf_counter() - started, base_s))

    print(f"\nmutation run on {machine}; seed {args.seed}; {time.perf_counter() - t0:.0f} s\n")
    print(f"{'module':<24} {'sites':>5} {'run':>4} {'killed':>6} {'timeout':>7} {'survived':>8} {'killed %':>8} {'s':>6}")
    for module, n, ran, c, secs, _ in rows:
        dead = c["killed"] + c["timeout"]
        share = 100.0 * dead / ran if ran else float("nan")
        print(f"{module:<24} {n:>5} {ran:>4} {c['killed']:>6} {c['timeout']:>7} {c['survived'] + c['none']:>8} "
              f"{share:>7.1f}% {secs:>6.0f}")
    print("\nsurvivors:")
    for site, outcome in survivors:
        print(f"  {site.module}:{site.line} {site.function or '<module>'}: {site.what}"
              + (" (no test selected)" if outcome == "none" else ""))
    if args.survivors:
        lines = [f"Mutation run on {machine}, seed {args.seed}.", "",
                 "| module | line | function | mutation |", "|---|---|---|---|"]
        lines += [f"| {s.module} | {s.line} | {s.function or '-'} | `{s.what}` |" for s, _ in survivors]
        Path(args.survivors).write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
