"""The README: short, its Python blocks (and the docs') run verbatim, its links resolve and
each figure names the command that produced it."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def test_the_readme_is_at_most_16_kb():
    assert len(README.encode("utf-8")) <= 16 * 1024


BLOCKS = [(path.name, block) for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
          for block in re.findall(r"```python\n(.*?)```", path.read_text(encoding="utf-8"), re.S)]


@pytest.mark.slow
@pytest.mark.parametrize("page, block", BLOCKS, ids=[f"{p}-{n}" for n, (p, _) in enumerate(BLOCKS)])
def test_each_python_block_of_the_readme_and_the_docs_runs(page, block):
    run = subprocess.run([sys.executable, "-c", block], cwd=ROOT, capture_output=True,
                         text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]


def test_every_relative_link_of_the_readme_resolves():
    links = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", README)
    local = [link for link in links if not link.startswith(("http://", "https://"))]
    assert local and all((ROOT / link).exists() for link in local), local


def test_every_readme_figure_names_the_command_behind_it():
    paragraphs = README.split("\n\n")
    for n, para in enumerate(paragraphs):
        for figure in re.findall(r"!\[[^]]*\]\((results/[^)]+)\)", para):
            near = " ".join(paragraphs[max(0, n - 2):n + 2])
            assert re.search(r"python scripts/\w+\.py|ev-srm-[a-z-]+|scripts/demo\.sh",
                             near), figure


def test_the_docs_site_lists_every_page():
    nav = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    pages = sorted(p.name for p in (ROOT / "docs").glob("*.md"))
    assert pages and all(f": {page}" in nav for page in pages), pages
