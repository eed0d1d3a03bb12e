"""Runs the shell and Python blocks of one Markdown page as written.

    run_doc_blocks.py --source SRC --build BUILD [--python PY] [--long]
                      [--list] [--keep] [--keep-going] [--timeout S] PAGE.md

The rules (docs/architecture.md, "Docs that run"):

- A fenced block tagged ```sh, ```bash or ```shell runs as a bash script
  (`set -eo pipefail`: any failing command fails the block); ```console runs
  its `$ ` lines (a line ending in `\\` continues the command) and ignores
  the rest, the output shown.
- A fenced block tagged ```python (or ```py) runs in one Python process per
  page, all the page's Python blocks in one namespace in order (a notebook;
  `__name__` is "__main__").
- Any other tag (text, json, cpp, cmake, ...) is shown only.
- An untagged fence or an indented code block is an error: every block says
  whether it runs.
- `<!-- doc-test: skip (REASON) -->` on its own line just before a block
  (blank lines between are allowed) keeps it from running;
  `<!-- doc-test: long (REASON) -->` runs it only with --long (the CTest
  label `long`). The reason is required; a marker on a block that would not
  run anyway, or followed by no block, is an error.

All blocks of the page run in order in one fresh temporary folder (the cwd of
every block; a `cd` or a variable does not carry to the next block, files
do). The docs assume the repository's root as the current folder, so the
folder holds a link to each top-level entry of SRC (data/, scripts/, mjcf/,
.venv, ...) except build*, out and .git, and `build` links to BUILD; outputs
(out/, trial.csv, ...) land in the temporary folder. A block that creates a
file in the source tree through those links fails the page (new untracked
files in git status, before and after). PATH starts with a folder holding `rtwin` (BUILD/rtwin) and `python`,
`python3` (PY); PYTHONPATH is BUILD/python; RTWIN_CACHE (rtwin.batch's
cache) is inside the temporary folder; MPLBACKEND is Agg.

Exit 0 when every block ran, 1 naming the page, the block's first line, its
exit status and the tail of its output otherwise, 2 for a malformed page or
bad arguments. The folder is removed unless a block failed or --keep.
"""

import argparse
import json
import os
import re
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time

RUN_SHELL = {"sh", "bash", "shell"}
RUN_CONSOLE = {"console"}
RUN_PYTHON = {"python", "py"}
MARKER = re.compile(r"^\s*<!--\s*doc-test:(.*?)-->\s*$")
MARKER_BODY = re.compile(r"^\s*(skip|long)\s*\((.*\S.*)\)\s*$")
FENCE_OPEN = re.compile(r"^(\s*)(`{3,}|~{3,})(.*)$")
LIST_ITEM = re.compile(r"^(\s*)([-*+]|\d{1,9}[.)])(\s+|$)")
TAIL_LINES = 40
CHILDREN = []           # the processes started (each the leader of its group)


class PageError(Exception):
    """A malformed page: file:line: message."""


class Block:
    def __init__(self, line, kind, lang, code, mode="run", reason=""):
        self.line = line        # 1-based line of the opening fence
        self.kind = kind        # "shell", "console", "python" or "shown"
        self.lang = lang
        self.code = code        # the block's text, fence indentation removed
        self.code_line = line + 1
        self.mode = mode        # "run", "skip" or "long"
        self.reason = reason


def _indent(line):
    return len(line) - len(line.lstrip(" "))


def parse(path, text):
    """The page's code blocks, in order. Raises PageError."""
    lines = text.split("\n")
    blocks = []
    errors = []
    marker = None           # (line, mode, reason) waiting for its block
    list_indent = 0         # content column of the list item we are in
    prev_blank = True
    i = 0

    def take_marker(block):
        nonlocal marker
        if marker is None:
            return
        mline, mode, reason = marker
        marker = None
        if block.kind == "shown":
            raise PageError(f"{path}:{mline}: doc-test: {mode} marks a block that does not run "
                            f"(```{block.lang or ''} at line {block.line})")
        block.mode, block.reason = mode, reason

    while i < len(lines):
        line = lines[i]
        m = FENCE_OPEN.match(line)
        if m and not (m.group(2)[0] == "`" and "`" in m.group(3)):
            ind, fence, info = len(m.group(1)), m.group(2), m.group(3).strip()
            start = i + 1
            body = []
            i += 1
            while i < len(lines):
                close = lines[i].strip()
                if close.startswith(fence[0] * len(fence)) and close.strip(fence[0]) == "":
                    break
                body.append(lines[i][min(ind, _indent(lines[i])):])
                i += 1
            else:
                raise PageError(f"{path}:{start}: the fence opened here is never closed")
            lang = info.split()[0].lower() if info else ""
            if not lang:
                errors.append(f"{path}:{start}: code block without a language: tag it ```sh or "
                              f"```python (it runs) or ```text, ```json, ... (shown only)")
            kind = ("shell" if lang in RUN_SHELL else "console" if lang in RUN_CONSOLE else
                    "python" if lang in RUN_PYTHON else "shown")
            block = Block(start, kind, lang, "\n".join(body) + "\n")
            take_marker(block)
            blocks.append(block)
            i += 1
            prev_blank = False
            continue
        if line.strip() == "":
            prev_blank = True
            i += 1
            continue
        ind = _indent(line)
        if prev_blank and ind >= list_indent + 4:
            errors.append(f"{path}:{i + 1}: indented code block: fence it, ```sh or ```python "
                          f"(it runs) or ```text (shown only)")
            while i < len(lines) and (lines[i].strip() == "" or _indent(lines[i]) >= list_indent + 4):
                i += 1
            continue
        mk = MARKER.match(line)
        if mk is None and re.match(r"^\s*<!--.*doc-test", line):
            raise PageError(f"{path}:{i + 1}: doc-test marker must read "
                            f"'<!-- doc-test: skip (REASON) -->' or '<!-- doc-test: long (REASON) -->'")
        if mk:
            if marker is not None:
                raise PageError(f"{path}:{marker[0]}: doc-test marker followed by no code block")
            body = MARKER_BODY.match(mk.group(1))
            if not body:
                raise PageError(f"{path}:{i + 1}: doc-test marker must read "
                                f"'<!-- doc-test: skip (REASON) -->' or "
                                f"'<!-- doc-test: long (REASON) -->'")
            marker = (i + 1, body.group(1), body.group(2).strip())
            i += 1
            prev_blank = False
            continue
        if marker is not None:
            raise PageError(f"{path}:{marker[0]}: doc-test marker followed by no code block")
        li = LIST_ITEM.match(line)
        if li and not line.lstrip().startswith("---"):
            list_indent = len(li.group(0)) if li.group(3) else len(li.group(1)) + 2
        elif line.startswith("#") or (prev_blank and ind < list_indent):
            list_indent = 0 if ind < 2 else min(list_indent, ind)
        prev_blank = False
        i += 1
    if marker is not None:
        errors.append(f"{path}:{marker[0]}: doc-test marker followed by no code block")
    if errors:
        raise PageError("\n".join(errors))
    return blocks


def console_script(code):
    """The commands of a ```console block: its `$ ` lines and continuations."""
    out, cont = [], False
    for line in code.split("\n"):
        if cont:
            out.append(line)
        elif line.startswith("$ "):
            out.append(line[2:])
        else:
            continue
        cont = line.rstrip().endswith("\\")
    return "\n".join(out) + "\n"


# The Python side: a process that execs the blocks it is sent in one
# namespace, each with its stdout and stderr (fd 1 and 2, so the extension's
# output too) in a log file. Protocol: one JSON line per block on fd 0, one
# JSON line back on the original fd 1.
def cpu_seconds(who):
    r = resource.getrusage(who)
    return r.ru_utime + r.ru_stime


def kernel():
    import builtins
    import traceback
    proto_in = os.fdopen(os.dup(0), "r")
    proto_out = os.fdopen(os.dup(1), "w")
    null = os.open(os.devnull, os.O_RDONLY)
    os.dup2(null, 0)
    namespace = {"__name__": "__main__", "__builtins__": builtins}
    for request in proto_in:
        msg = json.loads(request)
        sys.argv = [msg["file"]]
        log = os.open(msg["log"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(log, 1)
        os.dup2(log, 2)
        os.close(log)
        ok = True
        cpu0 = cpu_seconds(resource.RUSAGE_SELF) + cpu_seconds(resource.RUSAGE_CHILDREN)
        try:
            # Leading newlines: tracebacks give the page's own line numbers.
            code = compile("\n" * (msg["line"] - 1) + msg["code"], msg["file"], "exec")
            exec(code, namespace)
        except SystemExit as e:
            ok = e.code in (None, 0)
            if not ok:
                print(f"SystemExit({e.code!r})", file=sys.stderr)
        except BaseException as e:  # noqa: B036 - the block's failure, reported
            # From the block's own frame on: the kernel's frame is no news.
            traceback.print_exception(type(e), e, e.__traceback__.tb_next)
            ok = False
        sys.stdout.flush()
        sys.stderr.flush()
        cpu = cpu_seconds(resource.RUSAGE_SELF) + cpu_seconds(resource.RUSAGE_CHILDREN) - cpu0
        proto_out.write(json.dumps({"ok": ok, "cpu": cpu}) + "\n")
        proto_out.flush()


def tail(path, n=TAIL_LINES):
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            lines = f.read().splitlines()
    except OSError:
        return "(no output)"
    if not lines:
        return "(no output)"
    return "\n".join(lines[-n:])


def git_untracked_and_modified(src):
    if not os.path.exists(os.path.join(src, ".git")):
        return None
    r = subprocess.run(["git", "-C", src, "status", "--porcelain=v1", "--untracked-files=all", "-z"],
                       stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    if r.returncode != 0:
        return None
    # New untracked files only: a tracked file edited meanwhile is a developer's.
    return set(e for e in r.stdout.decode(errors="replace").split("\0") if e.startswith("?? "))


def start(*args, **kwargs):
    """Popen with SIGTERM held until the caller has the process (so a SIGTERM
    that ends the runner never leaves a child it did not know of); the child
    gets the usual mask."""
    held = {signal.SIGTERM}
    signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        proc = subprocess.Popen(*args, preexec_fn=lambda: signal.pthread_sigmask(signal.SIG_UNBLOCK, held),
                                start_new_session=True, **kwargs)
        CHILDREN.append(proc)
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, held)
    return proc


def kill_children():
    """Ends every process group the runner started that still runs."""
    for proc in CHILDREN:
        if proc.poll() is None:
            kill_group(proc)
    CHILDREN.clear()


def kill_group(proc):
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    proc.wait()


class Runner:
    def __init__(self, page, rel, args):
        self.page, self.rel, self.args = page, rel, args
        self.src = os.path.realpath(args.source)
        self.build = os.path.realpath(args.build)
        self.python = args.python
        self.kernel = None
        self.cpu = None     # CPU seconds of the last block (its processes, all threads)

    def setup(self):
        self.tmp = tempfile.mkdtemp(prefix="rtwin-docs-")
        self.logs = os.path.join(self.tmp, ".doc-test")
        os.mkdir(self.logs)
        bindir = os.path.join(self.logs, "bin")
        os.mkdir(bindir)
        os.symlink(os.path.join(self.build, "rtwin"), os.path.join(bindir, "rtwin"))
        for name in ("python", "python3"):
            os.symlink(self.python, os.path.join(bindir, name))
        for name in sorted(os.listdir(self.src)):
            if name.startswith("build") or name in ("out", ".git"):
                continue
            os.symlink(os.path.join(self.src, name), os.path.join(self.tmp, name))
        os.symlink(self.build, os.path.join(self.tmp, "build"))
        env = dict(os.environ)
        env["PATH"] = bindir + os.pathsep + env.get("PATH", "")
        env["PYTHONPATH"] = os.path.join(self.build, "python")
        env["PYTHONDONTWRITEBYTECODE"] = "1"
        env["RTWIN_CACHE"] = os.path.join(self.tmp, ".rtwin-cache")
        env["MPLBACKEND"] = "Agg"
        env.pop("PYTHONHOME", None)
        self.env = env

    def run_shell(self, block, script):
        path = os.path.join(self.logs, f"block_{block.line}.sh")
        with open(path, "w", encoding="utf-8") as f:
            f.write("set -eo pipefail\n" + script)
        log = os.path.join(self.logs, f"block_{block.line}.log")
        cpu0 = cpu_seconds(resource.RUSAGE_CHILDREN)
        with open(log, "wb") as out:
            proc = start(["bash", path], cwd=self.tmp, env=self.env, stdin=subprocess.DEVNULL,
                         stdout=out, stderr=subprocess.STDOUT)
            try:
                rc = proc.wait(timeout=self.args.timeout)
            except subprocess.TimeoutExpired:
                kill_group(proc)
                return f"timed out after {self.args.timeout} s", log
            # A block's background processes end with it.
            try:
                os.killpg(proc.pid, signal.SIGTERM)
            except (ProcessLookupError, PermissionError):
                pass
        self.cpu = cpu_seconds(resource.RUSAGE_CHILDREN) - cpu0
        return (None if rc == 0 else f"exit status {rc}"), log

    def run_python(self, block):
        if self.kernel is None:
            with open(os.path.join(self.logs, "kernel.log"), "wb") as err:
                self.kernel = start([self.python, "-u", os.path.abspath(__file__), "--kernel"],
                                    cwd=self.tmp, env=self.env, stdin=subprocess.PIPE,
                                    stdout=subprocess.PIPE, stderr=err, text=True)
        log = os.path.join(self.logs, f"block_{block.line}.log")
        msg = {"file": self.rel, "line": block.code_line, "code": block.code, "log": log}
        self.kernel.stdin.write(json.dumps(msg) + "\n")
        self.kernel.stdin.flush()
        import selectors
        sel = selectors.DefaultSelector()
        sel.register(self.kernel.stdout, selectors.EVENT_READ)
        ready = sel.select(timeout=self.args.timeout)
        sel.close()
        if not ready:
            kill_group(self.kernel)
            self.kernel = None
            return f"timed out after {self.args.timeout} s", log
        reply = self.kernel.stdout.readline()
        if not reply:
            rc = self.kernel.wait()
            self.kernel = None
            return f"the Python process ended (exit status {rc})", log
        reply = json.loads(reply)
        self.cpu = reply["cpu"]
        return (None if reply["ok"] else "raised"), log

    def close_kernel(self):
        if self.kernel is None:
            return
        self.kernel.stdin.close()
        try:
            self.kernel.wait(timeout=60)
        except subprocess.TimeoutExpired:
            pass
        kill_group(self.kernel)
        self.kernel = None


def main(argv):
    if argv[1:] == ["--kernel"]:
        kernel()
        return 0
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("page")
    p.add_argument("--source", default=os.path.join(os.path.dirname(__file__), "..", ".."),
                   help="the repository's root (default: this script's)")
    p.add_argument("--build", help="the build folder (rtwin, python/)")
    p.add_argument("--python", default=sys.executable, help="the Python of the blocks")
    p.add_argument("--long", action="store_true", help="run the blocks marked long as well")
    p.add_argument("--list", action="store_true", help="list the blocks, run nothing")
    p.add_argument("--keep", action="store_true", help="keep the temporary folder")
    p.add_argument("--keep-going", action="store_true", help="run the blocks after a failure")
    p.add_argument("--timeout", type=float, default=900.0, help="seconds per block (default 900)")
    args = p.parse_args(argv[1:])
    if not args.timeout > 0:
        p.error(f"--timeout: must be > 0 (got {args.timeout})")
    rel = os.path.relpath(os.path.realpath(args.page), os.path.realpath(args.source))
    if rel.startswith(".."):
        rel = args.page
    try:
        with open(args.page, encoding="utf-8") as f:
            text = f.read()
    except OSError as e:
        print(f"run_doc_blocks: {args.page}: {e.strerror}", file=sys.stderr)
        return 2
    try:
        blocks = parse(rel, text)
    except PageError as e:
        for err in str(e).split("\n"):
            print(f"run_doc_blocks: {err}", file=sys.stderr)
        return 2
    if args.list:
        for b in blocks:
            what = b.mode + (f" ({b.reason})" if b.reason else "")
            print(f"{rel}:{b.line}: ```{b.lang} {b.kind if b.kind != 'shown' else 'shown only'}"
                  f"{'' if b.kind == 'shown' else ': ' + what}")
        return 0
    if not args.build:
        p.error("--build is required to run blocks")
    if not os.access(os.path.join(args.build, "rtwin"), os.X_OK):
        print(f"run_doc_blocks: --build {args.build}: no rtwin executable there", file=sys.stderr)
        return 2
    todo = [b for b in blocks if b.kind != "shown" and (b.mode == "run" or (b.mode == "long" and args.long))]
    for b in blocks:
        if b.kind != "shown" and b not in todo:
            print(f"run_doc_blocks: {rel}:{b.line}: ```{b.lang} not run: {b.mode} ({b.reason})")
    if not todo:
        print(f"run_doc_blocks: {rel}: no block to run ({len(blocks)} block(s) shown or marked)")
        return 0

    # SIGTERM (ctest's timeout, a kill) ends the blocks' processes as well.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(128 + signal.SIGTERM))
    runner = Runner(args.page, rel, args)
    before = git_untracked_and_modified(runner.src)
    runner.setup()
    failures = []
    t_page = time.monotonic()
    try:
        for b in todo:
            t0 = time.monotonic()
            runner.cpu = None
            if b.kind == "python":
                err, log = runner.run_python(b)
            else:
                script = console_script(b.code) if b.kind == "console" else b.code
                err, log = runner.run_shell(b, script)
            dt = time.monotonic() - t0
            took = f"{dt:.1f} s" + ("" if runner.cpu is None else f", CPU {runner.cpu:.1f} s")
            label = f"{rel}:{b.line}: ```{b.lang}" + (" (long)" if b.mode == "long" else "")
            if err is None:
                print(f"run_doc_blocks: {label} ok, {took}", flush=True)
                continue
            failures.append(b)
            print(f"run_doc_blocks: {label} FAILED ({err}, {took}); last lines of its output:\n"
                  f"{tail(log)}\n", file=sys.stderr, flush=True)
            if not args.keep_going:
                break
    finally:
        if sys.exc_info()[0] is not None:
            kill_children()                 # interrupted (SIGTERM, Ctrl-C): no waiting
            runner.kernel = None
        runner.close_kernel()
    after = git_untracked_and_modified(runner.src)
    if before is not None and after is not None and after - before:
        written = sorted(after - before)
        print(f"run_doc_blocks: {rel}: the blocks wrote into the source tree {runner.src}: "
              f"{', '.join(e[3:] for e in written[:10])}", file=sys.stderr)
        failures.append(None)
    total = time.monotonic() - t_page
    if failures:
        print(f"run_doc_blocks: {rel}: {len(failures)} failure(s) in {total:.1f} s; "
              f"the folder is kept: {runner.tmp}", file=sys.stderr)
        return 1
    print(f"run_doc_blocks: {rel}: {len(todo)} block(s) ran in {total:.1f} s")
    if args.keep:
        print(f"run_doc_blocks: the folder is kept: {runner.tmp}")
    else:
        shutil.rmtree(runner.tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
