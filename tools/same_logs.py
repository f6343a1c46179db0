"""Prove a refactor changes nothing: run the same simulations at two git revisions and compare
the MCAP files byte for byte.

    python tools/same_logs.py REV_BEFORE [REV_AFTER]      # REV_AFTER: the work tree

Each revision is checked out into a temporary git worktree and run with its own sources
(``PYTHONPATH``), in this Python environment. The cases: the forward walk on flat ground, over
the README's 40 mm pit, a seeded course, and marking time with every controller but one. Exit
status 0 when every file is identical, 1 otherwise.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import tempfile

CASES = {
    "flat": ["plans/forward_walk.yaml"],
    "pit": ["plans/forward_walk.yaml", "--bump", "x=1.27,y=0.1,length=0.4,width=0.18,height=-0.04"],
    "seeded": ["plans/turning.yaml", "--seed", "3", "--roughness", "0.01"],
    "no_damping": ["plans/marking_time.yaml", "--disable", "damping", "--seed", "1"],
}


def run_all(src_root: str, out_dir: str) -> dict[str, str]:
    env = dict(os.environ, PYTHONPATH=os.path.join(src_root, "src"))
    digests = {}
    for name, args in CASES.items():
        out = os.path.join(out_dir, f"{name}.mcap")
        cmd = [sys.executable, "-c", "from hubowalk.cli import main; main()", "simulate",
               os.path.join(src_root, args[0]), "-o", out, *args[1:]]
        subprocess.run(cmd, env=env, cwd=src_root, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL, check=False)
        with open(out, "rb") as fh:
            digests[name] = hashlib.sha256(fh.read()).hexdigest()
    return digests


def checkout(rev: str, where: str) -> str:
    subprocess.run(["git", "worktree", "add", "--detach", "-q", where, rev], check=True)
    return where


def main() -> int:
    if len(sys.argv) not in (2, 3):
        print(__doc__, file=sys.stderr)
        return 2
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    with tempfile.TemporaryDirectory() as tmp:
        roots = []
        try:
            roots.append(checkout(sys.argv[1], os.path.join(tmp, "before")))
            roots.append(checkout(sys.argv[2], os.path.join(tmp, "after")) if len(sys.argv) == 3
                         else here)
            results = []
            for i, root in enumerate(roots):
                out = os.path.join(tmp, f"out{i}")
                os.makedirs(out)
                results.append(run_all(root, out))
        finally:
            for root in roots:
                if root != here:
                    subprocess.run(["git", "worktree", "remove", "--force", root], check=False)
    same = True
    for name in CASES:
        a, b = results[0][name], results[1][name]
        print(f"{name:12s} {'identical' if a == b else 'DIFFERENT'}  {a[:16]} {b[:16]}")
        same &= a == b
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
