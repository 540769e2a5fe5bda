"""Where the scripts' results go: files written atomically, JSON and Markdown side by side, and
generated tables in README.md between a pair of markers."""

from __future__ import annotations

import json
from pathlib import Path


def fmt(v, spec=".3g") -> str:
    """A figure for a table: `spec`-formatted, or n/a for None."""
    return "n/a" if v is None else format(v, spec)


def write_atomic(path: Path, text: str) -> None:
    """Writes `text` to `path` through a temporary file renamed into place."""
    tmp = path.with_name(path.name + ".partial")
    tmp.write_text(text)
    tmp.replace(path)


def publish(out: Path, name: str, res: dict, md: str, readme_section: str | None = None) -> None:
    """Writes OUT/name.json and OUT/name.md, prints the Markdown, and with `readme_section` puts it
    into README.md between that section's markers."""
    write_atomic(out / f"{name}.json", json.dumps(res, indent=1))
    write_atomic(out / f"{name}.md", md)
    print(md)
    if readme_section:
        update_readme(Path(__file__).resolve().parents[2] / "README.md", md, readme_section)


def markers(who: str) -> tuple[str, str]:
    """The begin and end markers of the section that `scripts/<who>` writes."""
    return f"<!-- {who}:begin (written by scripts/{who}) -->", f"<!-- {who}:end -->"


def update_readme(readme: Path, table: str, who: str) -> bool:
    """Replaces the text between `who`'s markers with `table`; False if the markers are missing."""
    begin, end = markers(who)
    text = readme.read_text()
    if begin not in text or end not in text:
        print(f"{who}: {readme} has no {who} markers; not updated")
        return False
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    write_atomic(readme, head + begin + "\n" + table + end + tail)
    print(f"{who}: tables written into {readme}")
    return True
