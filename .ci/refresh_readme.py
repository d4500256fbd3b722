"""Reruns the README's ``console`` blocks and writes what each command prints back into the README, so that a
change of output is one command away from a README that passes its test (``conftest.py``). Run it from the
repository's root with the package installed: ``.venv/bin/python .ci/refresh_readme.py``. The commands run
in one temporary folder with ``examples/`` linked in, as in the test; review the diff before committing."""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BLOCK = re.compile(r"(```console\n)(\$ [^\n]*\n)(.*?)(```)", re.S)


def main() -> int:
    readme = ROOT / "README.md"
    text = readme.read_text()
    hoprs = Path(sys.executable).with_name("hoprs")
    with tempfile.TemporaryDirectory() as folder:
        (Path(folder) / "examples").symlink_to(ROOT / "examples", target_is_directory=True)

        def rerun(match: re.Match[str]) -> str:
            words = shlex.split(match.group(2)[2:])
            if words[0] == "hoprs":
                words[0] = str(hoprs)
            done = subprocess.run(words, capture_output=True, text=True, cwd=folder, check=False)
            print(f"{match.group(2).strip()}: exit {done.returncode}", file=sys.stderr)
            return match.group(1) + match.group(2) + done.stdout + match.group(4)

        readme.write_text(BLOCK.sub(rerun, text))
    return 0


if __name__ == "__main__":
    sys.exit(main())
