#!/usr/bin/env python3
"""Rewrites the includes of rtwin's public headers to the rtwin/ prefix.

    scripts/dev/prefix_includes.py [--check] [ROOT]

Every `#include "<folder>/..."` of a library folder whose headers are
installed (src, twin, replay, calibration, media, control, teleop, haptics,
experiments) becomes `#include "rtwin/<folder>/..."`, the form consumers of
the installed package write (docs/install.md); the build tree resolves it
through build/include/rtwin/ (src/base/CMakeLists.txt). Includes of folders
that are never installed (cli/, python/, tests/, bench/) stay as they are.
A contiguous block of quoted includes that was sorted before the rewrite is
sorted again after it (Google style), so no other order changes.

Idempotent: a second run changes nothing. Files under build*/, .venv/, out/
and .git/ are left alone. --check changes nothing and exits 1 when a file
would change (listing it). ROOT defaults to the repository (this file's
../..).
"""

import argparse
import os
import re
import sys

FOLDERS = ("src", "twin", "replay", "calibration", "media", "control", "teleop", "haptics",
           "experiments")
EXTENSIONS = (".h", ".hh", ".hpp", ".cc", ".cpp", ".cxx", ".inc")
SKIP = re.compile(r"^(build.*|\.venv|out|\.git)$")
INCLUDE = re.compile(r'^(\s*#\s*include\s+")((?:%s)/[^"]+)(".*)$' % "|".join(FOLDERS))
QUOTED = re.compile(r'^\s*#\s*include\s+"([^"]+)"')


def rewrite(text):
    lines = text.split("\n")
    out = []
    i = 0
    while i < len(lines):
        if not QUOTED.match(lines[i]):
            out.append(lines[i])
            i += 1
            continue
        # A contiguous block of quoted includes.
        j = i
        while j < len(lines) and QUOTED.match(lines[j]):
            j += 1
        block = lines[i:j]
        new = [INCLUDE.sub(r"\1rtwin/\2\3", line) for line in block]
        key = lambda line: QUOTED.match(line).group(1)
        if new != block and [key(b) for b in block] == sorted(key(b) for b in block):
            new.sort(key=key)
        out.extend(new)
        i = j
    return "\n".join(out)


def files(root):
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames if not SKIP.match(d))
        for name in sorted(filenames):
            if name.endswith(EXTENSIONS):
                yield os.path.join(dirpath, name)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", nargs="?",
                        default=os.path.dirname(os.path.dirname(os.path.dirname(
                            os.path.abspath(__file__)))))
    parser.add_argument("--check", action="store_true",
                        help="change nothing; exit 1 when a file would change")
    args = parser.parse_args()
    changed = []
    for path in files(args.root):
        with open(path, encoding="utf-8") as f:
            text = f.read()
        new = rewrite(text)
        if new != text:
            changed.append(os.path.relpath(path, args.root))
            if not args.check:
                tmp = path + ".tmp-prefix"
                with open(tmp, "w", encoding="utf-8") as f:
                    f.write(new)
                os.replace(tmp, path)
    verb = "would change" if args.check else "changed"
    for p in changed:
        print(f"{verb}: {p}")
    print(f"prefix_includes: {len(changed)} files {verb}", file=sys.stderr)
    return 1 if args.check and changed else 0


if __name__ == "__main__":
    sys.exit(main())
