"""The scenario reference page, written from :data:`rled.io.scenario.schema.SCHEMA`.

The loader checks keys against the same records, so the page cannot list a key the loader
refuses or miss one it accepts.
"""

from __future__ import annotations

from rled.io.scenario.schema import SCHEMA


def _cell(text: str) -> str:
    return text.replace("|", "\\|") or "–"


def schema_page() -> str:
    """The Markdown text of the scenario reference."""
    out = [
        "# Scenario keys",
        "",
        "Every key a scenario file may hold, per table, generated from the loader's own",
        "schema (`rled.io.scenario.schema.SCHEMA`) when the site is built. A key not listed",
        "here is refused with one line that names it (and the closest known key).",
        "",
    ]
    for table, keys in SCHEMA.items():
        out += [f"## `[{table}]`" if table else "## Top level", ""]
        out += ["| key | type | unit | default | allowed | meaning |", "|---|---|---|---|---|---|"]
        for k in keys:
            cells = (f"`{k.name}`", k.kind, k.unit, k.default, k.allowed, k.meaning)
            out.append("| " + " | ".join(_cell(c) for c in cells) + " |")
        out.append("")
    return "\n".join(out)
