"""The fenced ``bash`` blocks of ``README.md`` and ``docs/*.md``, and what the docs test does with
each (``test/test_docs_commands.py`` runs them).

A block runs as written unless the HTML comment on the line just before its fence says
otherwise (the comment does not show when the Markdown is rendered)::

    <!-- docs-test: skip, needs a real ROS install -->
    <!-- docs-test: long-running -->
    <!-- docs-test: except ./run-tests, the suite that runs this test -->

- no comment: the block runs with bash (``set -e``) and must exit 0;
- ``skip, REASON``: not runnable here; REASON is printed in the list of skipped blocks;
- ``long-running``: each line starts a process that runs until stopped; all are started in
  order, must still be running a few seconds later, and must exit 0 when stopped;
- ``except CMD, REASON``: the block runs without its lines that start with CMD.

Run as a script, this prints every block's fate: ``python test/docs_blocks.py``.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MARK = re.compile(r'<!--\s*docs-test:\s*(?P<mode>skip|long-running|except)\b\s*'
                  r'(?P<rest>.*?)\s*-->')
FENCE = re.compile(r'^```(\S*)\s*$')


@dataclass
class Block:
    doc: str                # path relative to the root
    line: int               # line of the opening fence (1-based)
    text: str
    mode: str = 'run'       # run, skip, long-running
    reason: str = ''
    without: str = ''       # except: lines starting with this are left out

    @property
    def id(self) -> str:
        return f'{self.doc}:{self.line}'

    def commands(self) -> list:
        """The block's command lines (comments and blank lines dropped, ``\\`` joined)."""
        out, cur = [], ''
        for raw in self.text.splitlines():
            line = raw.rstrip()
            if cur:
                line = cur + ' ' + line.lstrip()
                cur = ''
            if line.endswith('\\'):
                cur = line[:-1].rstrip()
                continue
            stripped = line.strip()
            if not stripped or stripped.startswith('#'):
                continue
            if self.without and stripped.startswith(self.without):
                continue
            out.append(stripped)
        return out

    def script(self) -> str:
        """The block as bash gets it (heredocs and indentation kept), less ``without`` lines."""
        lines = [ln for ln in self.text.splitlines()
                 if not (self.without and ln.strip().startswith(self.without))]
        return '\n'.join(lines) + '\n'


def docs() -> list:
    return [ROOT / 'README.md'] + sorted((ROOT / 'docs').glob('*.md'))


def blocks(paths=None) -> list:
    """Every ``bash`` block of the documents, in document order."""
    out = []
    for path in paths or docs():
        lines = path.read_text(encoding='utf-8').splitlines()
        i = 0
        while i < len(lines):
            m = FENCE.match(lines[i])
            if not m:
                i += 1
                continue
            lang, start = m.group(1), i
            j = i + 1
            while j < len(lines) and not lines[j].startswith('```'):
                j += 1
            if lang in ('bash', 'sh', 'shell', 'console'):
                b = Block(str(path.relative_to(ROOT)), start + 1, '\n'.join(lines[i + 1:j]))
                mark = MARK.search(lines[start - 1]) if start else None
                if mark:
                    b.mode = mark['mode']
                    rest = mark['rest'].lstrip(',').strip()
                    if b.mode == 'except':
                        b.mode = 'run'
                        b.without, _, b.reason = (s.strip() for s in rest.partition(','))
                    else:
                        b.reason = rest
                if b.mode == 'skip' and not b.reason:
                    raise ValueError(f'{b.id}: a skipped block needs a reason')
                out.append(b)
            i = j + 1
    return out


def main() -> int:
    found = blocks()
    print(f'{len(found)} bash blocks in README.md and docs/')
    for b in found:
        what = {'run': 'runs', 'long-running': 'runs, long-running',
                'skip': 'NOT RUN'}[b.mode]
        extra = f' (without {b.without}: {b.reason})' if b.without else \
            (f': {b.reason}' if b.reason else '')
        print(f'  {b.id:32} {what}{extra}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
