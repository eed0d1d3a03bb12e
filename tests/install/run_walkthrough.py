"""Runs the ```python blocks of chosen sections of a Markdown page in order,
in one namespace (a notebook), in the current folder; exits 1 naming the
section and block of the first one that fails.

    python run_walkthrough.py PAGE.md "SECTION TITLE" ...

A section is a heading (any level) with that exact title; its blocks are
those before the next heading of the same or a higher level.
"""

import re
import sys
import traceback


def section_blocks(text, title):
    lines = text.splitlines()
    blocks, level, inside, block = [], None, False, None
    for line in lines:
        if block is not None:
            if line.strip() == "```":
                blocks.append("\n".join(block))
                block = None
            else:
                block.append(line)
            continue
        m = re.match(r"^(#+)\s+(.*?)\s*$", line)
        if m:
            if inside and len(m.group(1)) <= level:
                break
            if m.group(2) == title:
                inside, level = True, len(m.group(1))
            continue
        if inside and line.strip() == "```python":
            block = []
    if level is None:
        raise SystemExit(f"run_walkthrough: no section '{title}'")
    if not blocks:
        raise SystemExit(f"run_walkthrough: section '{title}' has no python block")
    return blocks


def main(argv):
    if len(argv) < 3:
        raise SystemExit(__doc__)
    page = argv[1]
    with open(page, encoding="utf-8") as f:
        text = f.read()
    namespace = {"__name__": "__walkthrough__"}
    for title in argv[2:]:
        for i, code in enumerate(section_blocks(text, title), 1):
            print(f"run_walkthrough: {title}, block {i}", flush=True)
            try:
                exec(compile(code, f"{page}: {title}, block {i}", "exec"), namespace)
            except Exception:
                traceback.print_exc()
                print(f"run_walkthrough: {page}: '{title}', block {i} failed", file=sys.stderr)
                return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
