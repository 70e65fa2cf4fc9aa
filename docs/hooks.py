"""MkDocs hook: the figures live in ``results/`` (where the scripts write them), outside the
docs folder. Pages link them as ``../results/<name>.png``, which renders on a repository
browser; for the site, this hook adds each figure as a site file ``results/<name>.png`` and
rewrites those links to it."""

from __future__ import annotations

from pathlib import Path

from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[1]


def on_files(files, config):
    """Add every ``results/*.png`` to the site's files."""
    for png in sorted((ROOT / "results").glob("*.png")):
        files.append(File(f"results/{png.name}", src_dir=str(ROOT), dest_dir=config["site_dir"],
                          use_directory_urls=config["use_directory_urls"]))
    return files


def on_page_markdown(markdown, page, config, files):
    """Point ``../results/`` links at the site's copies."""
    return markdown.replace("](../results/", "](results/")
