"""The README's and docs' commands as a user types them: every block whose fence says `checked` (```sh checked,
```python checked) is run, its shell lines through the real command line, in one folder, in order, and each must
succeed. The marker is on the block, so lines added to it are checked too. Commands too slow for the suite
(build, sweep, report, bench) are left to their own tests and named in the skip list."""
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SLOW = {"build", "sweep", "report", "bench"}   # build: test_cli; sweep: test_sweep; report, bench: not in the suite
FENCE = re.compile(r"^```(\w+)[ \t]+checked[ \t]*\n(.*?)^```[ \t]*$", re.S | re.M)


def blocks(path):
    """[(language, text)] of the checked blocks of a Markdown file."""
    return [(m.group(1), m.group(2)) for m in FENCE.finditer(path.read_text())]


def commands(text):
    """The shell lines of a block, without their comments."""
    lines = []
    for line in text.splitlines():
        words = shlex.split(line, comments=True)
        if words:
            lines.append(words)
    return lines


def test_the_readme_has_checked_blocks():
    found = blocks(ROOT / "README.md")
    assert {lang for lang, _ in found} >= {"sh", "python"}
    assert sum(len(commands(text)) for lang, text in found if lang == "sh") >= 5


@pytest.mark.parametrize("document", [d for d in DOCUMENTS if blocks(d)], ids=lambda d: d.name)
def test_checked_commands_run(document, tmp_path, fmu_dir):
    build = tmp_path / "build"
    build.mkdir()
    for fmu in fmu_dir.glob("*.fmu"):   # the session's FMUs, fresh, where the README's commands look for them
        shutil.copy2(fmu, build / fmu.name)
    ran = 0
    for lang, text in blocks(document):
        if lang == "python":
            done = subprocess.run([sys.executable, "-c", text], cwd=tmp_path, capture_output=True, text=True,
                                  timeout=300)
            assert done.returncode == 0, f"{document.name}, python block:\n{text}\n{done.stderr[-2000:]}"
            ran += 1
            continue
        assert lang in ("sh", "shell", "console"), f"{document.name}: a checked block in {lang}"
        for words in commands(text):
            assert words[0] == "hydraulic-vsc", f"{document.name}: a checked command not of the tool: {words}"
            if words[1] in SLOW:
                continue
            done = subprocess.run([sys.executable, "-m", "hydraulic_vsc.cli", *words[1:]], cwd=tmp_path,
                                  capture_output=True, text=True, timeout=300)
            assert done.returncode == 0, f"{document.name}: {shlex.join(words)}\n{done.stderr[-2000:]}"
            assert "Traceback" not in done.stderr
            ran += 1
    assert ran
    # nothing was rebuilt behind the commands' backs (a stale copy would have cost a build)
    assert {p.name: p.stat().st_mtime for p in build.glob("*.fmu")} == \
        {p.name: p.stat().st_mtime for p in fmu_dir.glob("*.fmu")}
