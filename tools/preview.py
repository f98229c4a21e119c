"""Build a strict preview of some chapters only, for a contributor writing one.

    .venv/bin/python tools/preview.py chapters/03-dynamic-programming [exercises/ex02-dp/ex02-dp]

copies ``book/`` to a temporary folder with a table of contents that lists only the pages
named (plus the landing, notation and references pages), builds it the way ``make book``
does (warnings as errors, every chapter executed, static sliders), prints each page's
execution time and the folder of the built HTML.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("pages", nargs="+", help="pages relative to book/, without suffix")
    parser.add_argument("--out", help="folder for the preview (default: a new temp folder)")
    args = parser.parse_args()
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="rlcourse-preview-"))
    book = out / "book"
    if book.exists():
        shutil.rmtree(book)
    shutil.copytree(
        ROOT / "book", book, symlinks=True, ignore=shutil.ignore_patterns("_build", ".ipynb*")
    )
    # The exercises link is relative; point it at the checkout's exercises again.
    (book / "exercises").unlink()
    (book / "exercises").symlink_to(ROOT / "exercises")
    chapters = "\n".join(f"      - file: {page}" for page in args.pages)
    (book / "_toc.yml").write_text(
        "format: jb-book\nroot: intro\nparts:\n  - caption: Preview\n    chapters:\n"
        f"{chapters}\n      - file: notation\n      - file: references\n"
    )
    # No MPLBACKEND here: it would replace the kernel's inline backend and drop plt.show() figures.
    env = dict(os.environ, RLCOURSE_STATIC_WIDGETS="1")
    env.pop("MPLBACKEND", None)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    start = time.perf_counter()
    proc = subprocess.run(
        [
            str(Path(sys.executable).parent / "jupyter-book"),
            "build",
            str(book),
            "-W",
            "-n",
            "--keep-going",
        ],
        env=env,
    )
    print(f"\nbuilt in {time.perf_counter() - start:.1f} s: {book / '_build' / 'html'}")
    cache = book / "_build" / ".jupyter_cache"
    if cache.exists():
        subprocess.run(
            [str(Path(sys.executable).parent / "jcache"), "notebook", "-p", str(cache), "list"],
            env=env,
        )
    return proc.returncode


if __name__ == "__main__":
    sys.exit(main())
