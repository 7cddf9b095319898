"""Write docs/reference.md from the registered components' parameter declarations.

    python tools/gen_reference.py          # rewrite docs/reference.md
    python tools/gen_reference.py --check  # exit 1 if it is out of date (what tests/test_docs.py checks)

Only built-in components are listed (third-party plugins installed in this
environment document themselves: `hrlkit plugins`).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

REFERENCE = Path(__file__).resolve().parents[1] / "docs" / "reference.md"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only check that docs/reference.md is up to date")
    args = ap.parse_args()
    os.environ.pop("HRLKIT_BLOCK_PLUGINS", None)  # the reference lists every built-in component
    from hrlkit.reference import reference_markdown

    text = reference_markdown()
    if args.check:
        if not REFERENCE.exists() or REFERENCE.read_text() != text:
            print(f"{REFERENCE} is out of date: run python tools/gen_reference.py", file=sys.stderr)
            return 1
        return 0
    REFERENCE.write_text(text)
    print(f"wrote {REFERENCE} ({len(text.splitlines())} lines)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
