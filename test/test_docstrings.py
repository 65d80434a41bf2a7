"""The share of public callables under src/ with a docstring, reported, and held at least at
its floor, 95 %: a change that adds undocumented public functions or classes below it
fails here."""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FLOOR = 0.95                    # the bound; measured 1.000 (799 of 799) when it was set


def public_callables():
    """(module path, qualified name, has a docstring) for every public function, method and
    class of the packages' code (tests and generated files aside)."""
    for f in sorted(ROOT.glob('src/*/*/**/*.py')):
        if '/test/' in f.as_posix() or '.egg-info' in f.as_posix():
            continue
        stack = [(ast.parse(f.read_text()), '')]
        while stack:
            node, prefix = stack.pop()
            for ch in ast.iter_child_nodes(node):
                if isinstance(ch, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                    if not ch.name.startswith('_'):
                        yield f.relative_to(ROOT), prefix + ch.name, bool(ast.get_docstring(ch))
                    if isinstance(ch, ast.ClassDef):
                        stack.append((ch, prefix + ch.name + '.'))


def test_public_callables_have_docstrings_at_least_at_the_floor(capsys):
    found = list(public_callables())
    assert len(found) > 500                 # the walk found the packages
    share = sum(d for *_, d in found) / len(found)
    with capsys.disabled():
        print(f'\ndocstrings: {share:.1%} of {len(found)} public callables (floor {FLOOR:.0%})')
    missing = [f'{p}: {q}' for p, q, d in found if not d]
    assert share >= FLOOR, f'{share:.1%} < {FLOOR:.0%}; without one: ' + ', '.join(missing[:20])
