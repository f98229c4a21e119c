"""Build the book the one way it is built everywhere (``make book``, the test suite).

Strict (warnings are errors, ``-W -n --keep-going``), every chapter executed through the
execution cache, sliders precomputed (``RLCOURSE_STATIC_WIDGETS=1``), and the kernel left with
its own inline matplotlib backend: an ``MPLBACKEND`` inherited from the caller would silently
drop every ``plt.show()`` figure. When the table of contents or the configuration changed
since the last build, every page is rewritten (``--all``), since Sphinx would otherwise keep
the old navigation in pages whose source did not change; executed outputs stay cached.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BOOK = ROOT / "book"
STAMP = BOOK / "_build" / ".layout-stamp"


def needs_all_pages() -> bool:
    if not STAMP.is_file():
        return True
    built = STAMP.stat().st_mtime
    return any((BOOK / name).stat().st_mtime > built for name in ("_toc.yml", "_config.yml"))


def main() -> int:
    bindir = Path(sys.executable).parent
    if not (BOOK / "_vendor" / "mathjax" / "tex-mml-chtml.js").is_file():
        subprocess.run([sys.executable, str(ROOT / "tools" / "vendor_assets.py")], check=True)
    env = dict(os.environ, RLCOURSE_STATIC_WIDGETS="1")
    env.pop("MPLBACKEND", None)
    env["PATH"] = f"{bindir}{os.pathsep}{env.get('PATH', '')}"
    cmd = [str(bindir / "jupyter-book"), "build", str(BOOK), "-W", "-n", "--keep-going"]
    if needs_all_pages():
        cmd.append("--all")
    code = subprocess.run(cmd, env=env).returncode
    if code == 0:
        STAMP.touch()
    return code


if __name__ == "__main__":
    sys.exit(main())
