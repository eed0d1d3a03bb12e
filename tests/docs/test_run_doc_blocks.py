"""The docs runner (run_doc_blocks.py) on small pages: it runs what it should,
fails a broken block naming the page, line and output, and honours the
markers. The source tree is a small git repository of the test's own (so a
block that writes into it can be caught); the build is the real one
(RTWIN_BINARY_DIR), whose rtwin the blocks call."""

import os
import subprocess
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
RUNNER = os.path.join(HERE, "run_doc_blocks.py")
BUILD = os.environ.get("RTWIN_BINARY_DIR", os.path.join(HERE, "..", "..", "build"))


@pytest.fixture
def src(tmp_path):
    root = tmp_path / "src"
    (root / "data").mkdir(parents=True)
    (root / "data" / "numbers.txt").write_text("3\n4\n")
    subprocess.run(["git", "init", "-q", str(root)], check=True)
    subprocess.run(["git", "-C", str(root), "add", "."], check=True)
    return root


def run(src, text, *extra):
    page = src / "page.md"
    page.write_text(text)
    tmp = src.parent / "tmp"            # the runner's folders (kept on failure) stay in pytest's
    tmp.mkdir(exist_ok=True)
    env = dict(os.environ, TMPDIR=str(tmp))
    r = subprocess.run([sys.executable, RUNNER, "--source", str(src), "--build", BUILD, *extra, str(page)],
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=300, env=env)
    return r.returncode, r.stdout, r.stderr


GOOD = """# A page

```sh
rtwin --version > version.txt
test "$(pwd)" != "$RTWIN_SRC"
awk '{ s += $1 } END { print s }' data/numbers.txt > sum.txt
```

Shown only:

```text
rtwin nonsense --that-would-fail
```

```python
total = int(open("sum.txt").read())
assert total == 7, total
import rtwin
```

```python
assert total == 7          # the namespace carries over
assert __name__ == "__main__"
print(rtwin.MUJOCO_VERSION)
```

```console
$ echo console-ran > console.txt
this line is output, never run
$ test -s version.txt && \\
    grep -q console-ran console.txt
```
"""


def test_runs_the_blocks_in_order_in_one_temporary_folder(src):
    rc, out, err = run(src, GOOD.replace("$RTWIN_SRC", str(src)))
    assert rc == 0, out + err
    lines = GOOD.split("\n")
    for tag in ("```sh", "```python", "```console"):
        assert f"page.md:{lines.index(tag) + 1}: {tag} ok" in out
    assert "4 block(s) ran" in out
    assert not (src / "sum.txt").exists()
    assert list((src.parent / "tmp").iterdir()) == []      # removed after a clean run


def test_a_failing_shell_block_names_page_line_and_output(src):
    text = GOOD + "\nThen:\n\n```bash\necho about to fail\nfalse\necho never\n```\n"
    rc, out, err = run(src, text.replace("$RTWIN_SRC", str(src)))
    assert rc == 1
    line = text.split("\n").index("```bash") + 1
    assert f"page.md:{line}: ```bash FAILED (exit status 1" in err
    assert "about to fail" in err and "never" not in err
    assert "the folder is kept" in err
    kept = list((src.parent / "tmp").iterdir())
    assert len(kept) == 1 and (kept[0] / "sum.txt").read_text().strip() == "7"


def test_a_failing_python_block_gives_the_page_line(src):
    text = "```python\nx = 1\n\ny = undefined_name\n```\n"
    rc, out, err = run(src, text)
    assert rc == 1
    assert "page.md:1: ```python FAILED (raised" in err
    assert 'File "page.md", line 4' in err and "NameError" in err


def test_the_first_failure_stops_the_page_unless_keep_going(src):
    text = "```sh\nexit 3\n```\n\n```sh\necho second > second.txt\n```\n"
    rc, out, err = run(src, text)
    assert rc == 1 and "exit status 3" in err and "page.md:5" not in out + err
    rc, out, err = run(src, text, "--keep-going")
    assert rc == 1 and "page.md:5: ```sh ok" in out


def test_skip_and_long_markers(src):
    text = ("<!-- doc-test: skip (would install packages) -->\n```sh\nexit 1\n```\n\n"
            "<!-- doc-test: long (takes long) -->\n\n```sh\nexit 4\n```\n\n```sh\ntrue\n```\n")
    rc, out, err = run(src, text)
    assert rc == 0, out + err
    assert "page.md:2: ```sh not run: skip (would install packages)" in out
    assert "page.md:8: ```sh not run: long (takes long)" in out
    rc, out, err = run(src, text, "--long")
    assert rc == 1 and "page.md:8: ```sh (long) FAILED (exit status 4" in err
    assert "page.md:2" not in err


@pytest.mark.parametrize("text, message", [
    ("```\nrtwin replay x\n```\n", "page.md:1: code block without a language"),
    ("Text.\n\n    rtwin replay x\n", "page.md:3: indented code block"),
    ("<!-- doc-test: skip -->\n```sh\ntrue\n```\n", "page.md:1: doc-test marker must read"),
    ("<!-- doc-test: skip () -->\n```sh\ntrue\n```\n", "page.md:1: doc-test marker must read"),
    ("<!-- doc-test: later (why) -->\n```sh\ntrue\n```\n", "page.md:1: doc-test marker must read"),
    ("<!-- doc-test skip (why) -->\n```sh\ntrue\n```\n", "page.md:1: doc-test marker must read"),
    ("<!-- doc-test: skip (why) -->\nSome text.\n\n```sh\ntrue\n```\n",
     "page.md:1: doc-test marker followed by no code block"),
    ("<!-- doc-test: long (why) -->\n```json\n{}\n```\n", "page.md:1: doc-test: long marks a block that does not run"),
    ("```sh\ntrue\n", "page.md:1: the fence opened here is never closed"),
])
def test_malformed_pages_are_refused_before_anything_runs(src, text, message):
    rc, out, err = run(src, text)
    assert rc == 2, out + err
    assert message in err


def test_every_error_of_a_page_is_listed(src):
    rc, out, err = run(src, "```\na\n```\n\n    b\n\n```sh\nc\n```\n\n  ```\n  d\n  ```\n")
    assert rc == 2
    assert "page.md:1:" in err and "page.md:5:" in err and "page.md:11:" in err


def test_code_in_list_items(src):
    text = ("- an item\n  with a continuation\n\n  ```sh\n  echo in-list > list.txt\n  ```\n\n"
            "- another item, its paragraph:\n\n      an indented block in the item\n")
    rc, out, err = run(src, text)
    assert rc == 2 and "page.md:10: indented code block" in err
    rc, out, err = run(src, text.split("- another")[0])
    assert rc == 0, out + err


def test_a_block_that_writes_into_the_source_tree_fails(src):
    rc, out, err = run(src, "```sh\necho x > data/written.txt\n```\n")
    assert rc == 1
    assert "wrote into the source tree" in err and "data/written.txt" in err


def test_a_hanging_block_times_out(src):
    rc, out, err = run(src, "```sh\nsleep 30\n```\n", "--timeout", "1")
    assert rc == 1 and "timed out after 1.0 s" in err


def test_sigterm_ends_the_blocks_processes(src, tmp_path):
    import signal
    import time
    page = src / "page.md"
    page.write_text("```sh\necho $$ > pid.txt\nsleep 60\n```\n")
    env = dict(os.environ, TMPDIR=str(tmp_path))
    p = subprocess.Popen([sys.executable, RUNNER, "--source", str(src), "--build", BUILD, str(page)],
                         env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    for _ in range(200):
        found = list(tmp_path.glob("rtwin-docs-*/pid.txt"))
        if found and found[0].read_text().strip():
            break
        time.sleep(0.05)
    shell = int(found[0].read_text())
    p.send_signal(signal.SIGTERM)
    assert p.wait(timeout=30) == 128 + signal.SIGTERM
    time.sleep(0.2)
    with pytest.raises(ProcessLookupError):
        os.kill(shell, 0)
