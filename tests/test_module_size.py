"""No module of the packages is longer than 450 lines (issue 20's target).

Lines are physical lines (what an editor shows), blank lines and comments included: a file a
newcomer must scroll through is long whatever its lines hold. Split a module that grows past
the limit by concept (one concept per file), not by cutting it in halves.
"""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("api_schemas", "planning", "thermal", "service")
MAX_LINES = 450


def line_count(text: str) -> int:
    return len(text.splitlines())


def test_the_count_is_of_physical_lines() -> None:
    assert line_count("a\n\n# c\n") == 3 and line_count("") == 0 and line_count("x") == 1


def test_no_module_is_longer_than_450_lines() -> None:
    long = sorted(
        (n, path.relative_to(ROOT).as_posix())
        for package in PACKAGES
        for path in (ROOT / package).rglob("*.py")
        if (n := line_count(path.read_text(encoding="utf-8"))) > MAX_LINES
    )
    assert not long, "over 450 lines (split by concept): " + ", ".join(
        f"{p} ({n})" for n, p in long
    )
