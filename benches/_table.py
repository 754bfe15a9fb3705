"""The Markdown tables the bench scripts print."""

from __future__ import annotations

from collections.abc import Iterable, Sequence


def print_table(header: Sequence[str], align: str, rows: Iterable[Sequence[object]]) -> None:
    """Print a Markdown table; ``align`` has one letter per column, ``l`` (left) or ``r``."""
    print("| " + " | ".join(header) + " |")
    print("|" + "|".join("---:" if a == "r" else "---" for a in align) + "|")
    for row in rows:
        print("| " + " | ".join(str(cell) for cell in row) + " |")
