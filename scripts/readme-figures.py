#!/usr/bin/env python3
"""Copies the figure blocks of docs/benchmarks.md into the README.

A block is the text between `<!-- figures:NAME ... -->` and `<!-- /figures:NAME -->`; the
README holds an equally named pair of markers, and what is between them is replaced by the
block of docs/benchmarks.md, which is where figures are edited. With --check nothing is
written: the exit status is 1 (and the blocks that differ are named) when the README is out
of date. tests/docs.rs runs the same comparison.
"""
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
SOURCE = ROOT / "docs" / "benchmarks.md"
TARGET = ROOT / "README.md"
BLOCK = re.compile(r"(<!-- figures:([a-z0-9-]+)[^>]*-->\n)(.*?)(<!-- /figures:\2 -->)", re.S)


def blocks(text):
    return {m.group(2): m.group(3) for m in BLOCK.finditer(text)}


def main():
    check = "--check" in sys.argv[1:]
    source = blocks(SOURCE.read_text())
    readme = TARGET.read_text()
    wanted = blocks(readme)
    missing = sorted(set(wanted) - set(source))
    if missing:
        sys.exit(f"README.md names figure blocks docs/benchmarks.md lacks: {', '.join(missing)}")
    stale = sorted(n for n in wanted if wanted[n] != source[n])
    if check:
        if stale:
            print(f"README.md is out of date in: {', '.join(stale)} (run scripts/readme-figures.py)")
            sys.exit(1)
        return
    updated = BLOCK.sub(lambda m: m.group(1) + source[m.group(2)] + m.group(4), readme)
    if updated != readme:
        TARGET.write_text(updated)
        print(f"README.md: {', '.join(stale)} copied from docs/benchmarks.md")


if __name__ == "__main__":
    main()
