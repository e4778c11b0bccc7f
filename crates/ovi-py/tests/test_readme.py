"""The README's Python quick-start runs as written."""

import pathlib
import re

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"


def test_readme_quick_start():
    text = README.read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "the README has a python block"
    code = blocks[0]
    assert len(code.strip().splitlines()) <= 10
    exec(compile(code, str(README), "exec"), {"__name__": "__readme__"})
