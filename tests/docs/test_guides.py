"""The code of the guides in docs/ runs, block after block, as a test."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[2] / "docs"
GUIDES = sorted(DOCS.glob("add-a-*.md")) + sorted(DOCS.glob("tutorial-*.md"))


@pytest.mark.parametrize("guide", GUIDES, ids=[g.stem for g in GUIDES])
def test_guide_code_runs(guide):
    blocks = re.findall(r"```python\n(.*?)```", guide.read_text(), flags=re.DOTALL)
    assert blocks, f"{guide.name} has no python code"
    namespace: dict = {"__name__": f"guide_{guide.stem.replace('-', '_')}"}
    for number, block in enumerate(blocks, start=1):
        exec(compile(block, f"{guide.name} block {number}", "exec"), namespace)
