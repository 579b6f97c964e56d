"""Every command block of the README runs, as written, in a fresh shell.

The README's fenced blocks are ``sh`` (run with bash, after ``. .venv/bin/activate`` unless the
block activates itself, as the quick start does), ``python`` (run as a plain script) or ``text`` /
``toml`` (not commands). An unlabelled block is an error, so no command can hide from this test.
A block too long for the suite carries, on the line before it, a visible marker::

    <!-- docs-test: reduced, because REASON: "long text" -> "short text", ... -->

and runs with those replacements (each ``long text`` must occur in the block). All blocks run in
order in one scratch folder that links to the repository's files, so later blocks see what earlier
ones wrote (``study/`` for ``explore report``) and the repository itself stays clean.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
RUN = {"sh", "python"}
NOT_COMMANDS = {"text", "toml"}
MARKER = re.compile(r"^<!-- docs-test: reduced, because (?P<why>[^:]+): (?P<pairs>.+) -->$")
PAIR = re.compile(r'"([^"]+)" -> "([^"]*)"')
ACTIVATE = ". .venv/bin/activate"


@dataclass
class Block:
    line: int          # of the opening fence
    lang: str
    text: str
    reduced: str | None = None   # the reason, when the block runs reduced
    pairs: tuple = ()

    @property
    def id(self) -> str:
        return f"README.md:{self.line}-{self.lang}" + ("-reduced" if self.reduced else "")

    def command(self) -> str:
        text = self.text
        for long, short in self.pairs:
            text = text.replace(long, short)
        return text


def readme_blocks(text: str) -> list[Block]:
    """The fenced blocks of ``text`` in order, with their reduction markers."""
    lines = text.split("\n")
    blocks, i = [], 0
    while i < len(lines):
        m = re.match(r"^```(\S*)\s*$", lines[i])
        if not m:
            i += 1
            continue
        start, lang = i, m.group(1)
        j = i + 1
        while not lines[j].startswith("```"):
            j += 1
        block = Block(start + 1, lang, "\n".join(lines[i + 1:j]) + "\n")
        before = lines[start - 1] if start else ""
        marker = MARKER.match(before.strip())
        if marker:
            block.reduced = marker["why"]
            block.pairs = tuple(PAIR.findall(marker["pairs"]))
        blocks.append(block)
        i = j + 1
    return blocks


BLOCKS = readme_blocks(README.read_text())


def test_every_block_is_labelled_and_every_reduction_applies():
    for b in BLOCKS:
        assert b.lang in RUN | NOT_COMMANDS, f"{b.id}: label the block (sh, python, text or toml)"
        if b.reduced is not None:
            assert b.lang in RUN and b.pairs, b.id
            for long, _ in b.pairs:
                assert long in b.text, f"{b.id}: the reduction {long!r} no longer matches the block"
    markers = sum(1 for line in README.read_text().splitlines() if "docs-test" in line)
    assert markers == sum(1 for b in BLOCKS if b.reduced), "a docs-test marker is not before a block"


def test_the_parser_on_a_hand_made_page():
    page = ('x\n<!-- docs-test: reduced, because slow: "--reps 500" -> "--reps 2" -->\n```sh\n'
            'explore sweep --reps 500\n```\n\n```python\nprint(1)\n```\n```text\nout\n```\n')
    a, b, c = readme_blocks(page)
    assert (a.line, a.lang, a.reduced, a.command()) == (3, "sh", "slow", "explore sweep --reps 2\n")
    assert (b.lang, b.text, b.reduced) == ("python", "print(1)\n", None)
    assert c.lang == "text"


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    """A folder whose entries link to the repository's (``.venv`` included)."""
    stale = subprocess.run(["make", "-q", "install"], cwd=ROOT, capture_output=True).returncode
    if stale:  # the README's `make run` would reinstall through the links, writing their paths
        pytest.fail(".venv is older than requirements.lock or a pyproject.toml: run `make install` "
                    "first (else the README's `make run` reinstalls into .venv from this test's "
                    "scratch folder, and .venv's scripts point at a folder that is then deleted)")
    where = tmp_path_factory.mktemp("readme")
    for entry in ROOT.iterdir():
        if entry.name in (".git",) or entry.name.startswith(".pytest"):
            continue
        (where / entry.name).symlink_to(entry)
    return where


def fresh_shell_env() -> dict:
    """This environment without the project's virtual environment on PATH (a fresh shell)."""
    env = dict(os.environ)
    venv_bin = str(ROOT / ".venv" / "bin")
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep)
                                  if p and Path(p).resolve() != Path(venv_bin).resolve())
    env.pop("VIRTUAL_ENV", None)
    env.pop("PYTHONPATH", None)
    return env


@pytest.mark.parametrize("block", [b for b in BLOCKS if b.lang in RUN], ids=lambda b: b.id)
def test_readme_block_runs(block, scratch):
    command = block.command()
    if block.lang == "sh":
        script = command if ACTIVATE in command else f"{ACTIVATE}\n{command}"
        argv = ["bash", "-e", "-o", "pipefail", "-c", script]
    else:
        path = scratch / f"readme_block_{block.line}.py"
        path.write_text(command)
        argv = [str(ROOT / ".venv" / "bin" / "python"), path.name]
    r = subprocess.run(argv, cwd=scratch, env=fresh_shell_env(), capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, f"{block.id} failed ({r.returncode}):\n{command}\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    assert "Traceback" not in r.stderr, r.stderr
