"""Writes a generated table into README.md between a pair of markers (atomically)."""

from __future__ import annotations

from pathlib import Path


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
    tmp = readme.with_name(readme.name + ".partial")
    tmp.write_text(head + begin + "\n" + table + end + tail)
    tmp.replace(readme)
    print(f"{who}: tables written into {readme}")
    return True
