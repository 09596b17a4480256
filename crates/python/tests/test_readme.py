"""The README's Python quick start runs as written, from the repository root."""

import os
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[3]


def test_readme_quick_start_runs(capsys):
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## From Python"):]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    assert len(code.strip().splitlines()) <= 16
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        exec(compile(code, "README.md", "exec"), {})
    finally:
        os.chdir(cwd)
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("(25,)") and out[-1].startswith("(3, 51, 25) (3, 50, 4)")
