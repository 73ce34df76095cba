"""Put the generated tables into the documents that show them.

    python3 scripts/splice_tables.py

Run it after `scripts/experiment-reports.sh` (in a clean clone, as that
script says). Each table sits between its markers, `<!-- NAME -->` and
`<!-- /NAME -->`, and is replaced whole:

* README.md, `claims-quick` and `claims-plateau`: the rows of
  `results/experiments/claims-<budget>.md`;
* docs/experiments.md, `claims-paper`: the rows of `claims-paper.md`;
* docs/experiments.md, `compute`: the output of `scripts/compute_table.py`.

A marker pair that is missing is an error (nothing is written), and so is
a claims file that is: the documents never show a table that was not
generated. The prose around the tables (the numbers it quotes) is still
written by hand; the test of the committed reports checks the rows.
"""

from __future__ import annotations

import os
import subprocess
import sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")


def claims_table(budget: str) -> str:
    path = os.path.join(ROOT, "results", "experiments", f"claims-{budget}.md")
    with open(path, encoding="utf-8") as f:
        rows = [line for line in f.read().splitlines() if line.startswith("|")]
    if len(rows) < 3:
        sys.exit(f"{path}: no claims table")
    return "\n".join(rows)


def compute_table() -> str:
    script = os.path.join(ROOT, "scripts", "compute_table.py")
    return subprocess.run(
        [sys.executable, script], check=True, capture_output=True, text=True
    ).stdout.rstrip("\n")


def splice(text: str, name: str, table: str, doc: str) -> str:
    start, end = f"<!-- {name} -->", f"<!-- /{name} -->"
    i, j = text.find(start), text.find(end)
    if i < 0 or j < i:
        sys.exit(f"{doc}: no {start} … {end} pair")
    return text[: i + len(start)] + "\n\n" + table + "\n\n" + text[j:]


def main() -> None:
    plan = {
        "README.md": [
            ("claims-quick", claims_table("quick")),
            ("claims-plateau", claims_table("plateau")),
        ],
        "docs/experiments.md": [
            ("claims-paper", claims_table("paper")),
            ("compute", compute_table()),
        ],
    }
    out = {}
    for doc, tables in plan.items():
        with open(os.path.join(ROOT, doc), encoding="utf-8") as f:
            text = f.read()
        for name, table in tables:
            text = splice(text, name, table, doc)
        out[doc] = text
    for doc, text in out.items():
        with open(os.path.join(ROOT, doc), "w", encoding="utf-8") as f:
            f.write(text)
        print(f"{doc}: tables spliced")


if __name__ == "__main__":
    main()
