"""Fingerprints of every command's outputs on small settings, to prove a refactor changed no number.

Runs each command below into a scratch directory and records a SHA-256 per output
file: every CSV and JSON file byte for byte, and ``summary.json``'s ``results`` with
wall-clock fields (``wall_s``, ``wall_seconds``) removed. PNGs are listed too, but
only as information: matplotlib may legitimately change a pixel.

    python bench/check_outputs.py --save before.json      # on the old commit
    python bench/check_outputs.py --against before.json   # on the new one: exit 1 on a change
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

#: (name, arguments) of each run; every one is seeded and small.
RUNS: tuple[tuple[str, list[str]], ...] = (
    ("gauss", ["gauss", "--dim", "4", "--samples", "2000", "--seed", "11"]),
    (
        "neuroevo",
        ["neuroevo", "--compare", "--trials", "2", "--budget", "400", "--test-episodes", "5"],
    ),
    (
        "riverswim",
        [
            "riverswim",
            "--variant",
            "standard",
            "--variant",
            "uniform-reward",
            "--horizon",
            "3000",
            "--runs",
            "3",
            "--record",
            "log:20",
        ],
    ),
    ("shape", ["shape", "--learn", "--runs", "3", "--steps", "2000"]),
    (
        "doublepole",
        [
            "doublepole",
            "--optimizer",
            "cma,random,nac",
            "--sigma0",
            "1",
            "--theta-max",
            "10",
            "--alpha",
            "0.01",
            "--nac-sigma",
            "1",
            "--trials",
            "3",
            "--budget",
            "300",
        ],
    ),
    ("landscape", ["landscape", "--grid", "21"]),
    ("assignment", ["assignment", "--quick"]),
)
SEED = ["--seed", "2025"]
WALL_CLOCK_KEYS = {"wall_s", "wall_seconds"}


def _strip_wall_clock(value):
    if isinstance(value, dict):
        return {k: _strip_wall_clock(v) for k, v in value.items() if k not in WALL_CLOCK_KEYS}
    if isinstance(value, list):
        return [_strip_wall_clock(v) for v in value]
    return value


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def fingerprint(run_dir: Path) -> dict[str, str]:
    """SHA-256 of each file below ``run_dir`` (summary.json: its results only)."""
    out: dict[str, str] = {}
    hidden = (".orl.lock", ".orl-staging")  # the run's lock and staging area, not outputs
    for path in sorted(p for p in run_dir.rglob("*") if p.is_file()):
        if any(part in hidden for part in path.relative_to(run_dir).parts):
            continue
        relative = path.relative_to(run_dir).as_posix()
        if path.name == "summary.json":
            results = _strip_wall_clock(json.loads(path.read_text())["results"])
            out[relative + "#results"] = _digest(json.dumps(results, sort_keys=True).encode())
        elif path.name == "trials.jsonl":
            lines = [_strip_wall_clock(json.loads(x)) for x in path.read_text().splitlines() if x]
            # the log's order depends on which worker finished first
            text = sorted(json.dumps(x, sort_keys=True) for x in lines if x.get("kind") == "trial")
            out[relative + "#trials"] = _digest("\n".join(text).encode())
        else:
            out[relative] = _digest(path.read_bytes())
    return out


def run_all(orl: list[str], workers: str | None) -> dict[str, dict[str, str]]:
    prints: dict[str, dict[str, str]] = {}
    with tempfile.TemporaryDirectory() as scratch:
        for name, args in RUNS:
            out = Path(scratch) / name
            extra = ["--workers", workers] if workers and name != "landscape" else []
            if name in ("gauss", "landscape", "assignment"):
                extra = []
            cmd = [*orl, *args, *([] if "--seed" in args else SEED), *extra, "--out", str(out)]
            done = subprocess.run(cmd, capture_output=True, text=True)
            if done.returncode != 0:
                raise SystemExit(f"{' '.join(cmd)} exited {done.returncode}: {done.stderr}")
            prints[name] = fingerprint(out)
            print(f"{name}: {len(prints[name])} files", file=sys.stderr)
    return prints


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--save", type=Path, help="write the fingerprints to this JSON file")
    parser.add_argument("--against", type=Path, help="compare with fingerprints saved earlier")
    parser.add_argument("--workers", default="2", help="--workers for the commands that take it")
    args = parser.parse_args()
    orl = shutil.which("orl")
    if orl is None:
        raise SystemExit("orl is not on PATH: pip install -e . first")
    prints = run_all([orl], args.workers)
    if args.save:
        args.save.write_text(json.dumps(prints, indent=1, sort_keys=True) + "\n")
    if args.against is None:
        return 0
    before = json.loads(args.against.read_text())
    changed = 0
    for name in sorted(set(before) | set(prints)):
        old, new = before.get(name, {}), prints.get(name, {})
        for file in sorted(set(old) | set(new)):
            if old.get(file) == new.get(file):
                continue
            if file.endswith(".png") and file in old and file in new:
                print(f"note  {name}/{file}: pixels differ (not a number)")
                continue
            changed += 1
            state = "missing" if file not in new else "new" if file not in old else "changed"
            if state == "new" and file.endswith("trials.jsonl#trials"):
                print(f"note  {name}/{file}: new resume log (the command gained --resume)")
                continue
            print(f"FAIL  {name}/{file}: {state}")
    total = sum(len(p) for p in prints.values())
    print(f"{total} files compared, {changed} differ")
    return 1 if changed else 0


if __name__ == "__main__":
    raise SystemExit(main())
