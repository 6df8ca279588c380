#!/usr/bin/env python3
"""The library's public surface, counted two ways (issue 33's figure):

- rustdoc's list of every public item (`cargo doc --no-deps`, target/doc/isolate/all.html:
  structs, enums, traits, functions, type aliases and constants reachable from the crate
  root, one line each; methods are not listed);
- `pub` declarations in the library's sources (src/ outside the binary's main.rs and cli/):
  items (fn, struct, enum, trait, type, const, static, union; methods included), then
  `pub mod` and `pub use` lines, and `pub` fields; `pub(crate)` and `pub(super)` are not
  public and are counted apart.

Run from anywhere: python3 scripts/public-surface.py [--no-doc]
"""
import collections
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ITEM = re.compile(
    r"^\s*pub\s+(?:async\s+)?(?:unsafe\s+)?(?:const\s+(?=fn))?(fn|struct|enum|trait|type|const|static|mod|use|union)\b"
)
FIELD = re.compile(r"^\s*pub\s+[a-z_][a-z0-9_]*\s*:")
NARROW = re.compile(r"^\s*pub\((?:crate|super|in [^)]*)\)")


def sources():
    src = os.path.join(ROOT, "src")
    for d, _, files in os.walk(src):
        if d.startswith(os.path.join(src, "cli")):
            continue
        for f in files:
            path = os.path.join(d, f)
            if f.endswith(".rs") and path != os.path.join(src, "main.rs"):
                yield path


def main():
    kinds = collections.Counter()
    fields = narrowed = 0
    for path in sources():
        with open(path, encoding="utf-8") as f:
            for line in f:
                m = ITEM.match(line)
                if m:
                    kinds[m.group(1)] += 1
                elif FIELD.match(line):
                    fields += 1
                if NARROW.match(line):
                    narrowed += 1
    items = sum(kinds.values()) - kinds["mod"] - kinds["use"]
    print(f"pub items: {items} (fn {kinds['fn']}, struct {kinds['struct']}, enum {kinds['enum']}, "
          f"const {kinds['const']}, other {items - kinds['fn'] - kinds['struct'] - kinds['enum'] - kinds['const']})")
    print(f"pub mod: {kinds['mod']}, pub use: {kinds['use']}, pub fields: {fields}, "
          f"pub(crate)/pub(super): {narrowed}")
    if "--no-doc" in sys.argv[1:]:
        return
    subprocess.run(["cargo", "doc", "--no-deps", "-q", "-p", "isolate"], cwd=ROOT, check=True)
    with open(os.path.join(ROOT, "target/doc/isolate/all.html"), encoding="utf-8") as f:
        listed = re.findall(r'<li><a href="[^"]+">[^<]+</a></li>', f.read())
    print(f"rustdoc's list of public items: {len(listed)}")


if __name__ == "__main__":
    main()
