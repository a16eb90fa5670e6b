"""The shape of ``brakesim/``: code lines (no blanks, comments or docstrings), the longest
functions, the widest signatures and any import cycle between its modules.

    python benchmarks/code_shape.py [package-dir]
"""

from __future__ import annotations

import ast
import io
import sys
import tokenize
from pathlib import Path


def code_lines(source: str) -> int:
    """Lines holding code: not blank, not only a comment, not part of a docstring."""
    tree = ast.parse(source)
    doc_lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(
                    getattr(body[0], "value", None), ast.Constant) and isinstance(
                    body[0].value.value, str):
                doc_lines.update(range(body[0].lineno, body[0].end_lineno + 1))
    lines: set[int] = set()
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type in (tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT,
                        tokenize.DEDENT, tokenize.ENDMARKER):
            continue
        for ln in range(tok.start[0], tok.end[0] + 1):
            if ln not in doc_lines:
                lines.add(ln)
    return len(lines)


def functions(path: Path, tree: ast.AST):
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            a = node.args
            n_args = len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs)
            n_args += bool(a.vararg) + bool(a.kwarg)
            if a.args and a.args[0].arg in ("self", "cls"):
                n_args -= 1
            yield (f"{path}:{node.lineno} {node.name}", node.end_lineno - node.lineno + 1,
                   n_args)


def imports(pkg: Path) -> dict[str, set[str]]:
    """module -> brakesim modules it imports at module level."""
    out: dict[str, set[str]] = {}
    for p in pkg.rglob("*.py"):
        mod = ".".join(p.relative_to(pkg.parent).with_suffix("").parts)
        mod = mod.removesuffix(".__init__")
        deps = set()
        for node in ast.parse(p.read_text()).body:
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                deps.add(node.module)
            elif isinstance(node, ast.ImportFrom) and node.level:
                base = mod.split(".")[: -node.level + (p.name == "__init__.py")]
                deps.add(".".join(base + ([node.module] if node.module else [])))
            elif isinstance(node, ast.Import):
                deps.update(a.name for a in node.names)
        out[mod] = {d for d in deps if d.startswith(pkg.name)}
    return out


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Cycles among module-level imports (Tarjan's strongly connected components)."""
    index, low, stack, on, comps, n = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = n[0]
        n[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in graph:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return comps


def main() -> None:
    pkg = Path(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).parents[1] / "brakesim")
    total, funcs = 0, []
    for p in sorted(pkg.rglob("*.py")):
        src = p.read_text()
        total += code_lines(src)
        funcs.extend(functions(p.relative_to(pkg.parent), ast.parse(src)))
    print(f"code lines in {pkg.name}/: {total}")
    print("longest functions:")
    for name, length, _ in sorted(funcs, key=lambda f: -f[1])[:5]:
        print(f"  {length:4d} lines  {name}")
    print("most parameters:")
    for name, _, nargs in sorted(funcs, key=lambda f: -f[2])[:5]:
        print(f"  {nargs:4d} params {name}")
    print(f"functions over 100 lines: {sum(f[1] > 100 for f in funcs)}, over 12 parameters: "
          f"{sum(f[2] > 12 for f in funcs)}")
    cyc = cycles(imports(pkg))
    print("import cycles (module level):", cyc or "none")


if __name__ == "__main__":
    main()
