"""Regenerate the Fig. 8 table of docs/results.md from the default model (between its markers).

`python -m tools.results_table` from the repository root: run it when the model changes, together
with the golden labels of tests/study/test_fig8_golden.py (which checks the page's table)."""

from __future__ import annotations

from pathlib import Path

import synstand
from synstand.study import fig8

PAGE = Path(__file__).resolve().parents[1] / "docs" / "results.md"


def main() -> None:
    """Replace the table between the markers with a freshly computed one."""
    text = PAGE.read_text()
    a, b = text.index(fig8.TABLE_BEGIN), text.index(fig8.TABLE_END) + len(fig8.TABLE_END)
    PAGE.write_text(text[:a] + fig8.table_markdown(synstand.Model.default()) + text[b:])
    print(f"wrote the Fig. 8 table of {PAGE}")


if __name__ == "__main__":
    main()
