"""The manhole exchange law over Rubinato et al.'s (2017) 36 steady tests: law ÷ measured per scenario.

    python benchmarks/rubinato_exchange.py [--all]

Reads the packaged table (floodsph/data/validation/rubinato2017_manhole_exchange_steady.csv) and
prints the Markdown table of docs/METHOD.md ("Sewer ↔ street exchange"); --all adds one line per test.
"""

from __future__ import annotations

import argparse

from floodsph.validation.exchange import ratio_table, rubinato_ratios


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--all", action="store_true", help="also one line per test")
    args = p.parse_args(argv)
    rows = rubinato_ratios()
    print("\n".join(ratio_table(rows)))
    if args.all:
        for r in rows:
            print(r)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
