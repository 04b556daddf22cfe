"""Benchmark of ``orl report`` on an assignment directory: all three formats (target <= 5 s).

Times ``orl report DIR --out TMP`` as a subprocess (interpreter start, imports,
reading the run, HTML, Markdown and PDF) ``--repeats`` times and prints the median,
beside a baseline measured in the same run: the interpreter starting and importing
the CLI (``orl`` doing nothing), and the ratio of the two. Then the in-process time
of each format (pandoc converts the prose and its math; Typst typesets the PDF).
The CPU it ran on is printed first. DIR defaults to the committed run of
``orl assignment --seed 2025`` in docs/assignment/run; any run directory works.

Usage: ``python bench/bench_report.py [DIR] [--repeats 5]``
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 5.0


def orl() -> list[str]:
    return [sys.executable, "-c", "from orlcli.cli.app import main; main()"]


def cpu_name() -> str:
    """The CPU's model name, as lscpu prints it (or the platform's word for it)."""
    import platform

    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def timed(command: list[str]) -> float:
    started = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - started


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", nargs="?", type=Path, default=ROOT / "docs/assignment/run")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    times, baseline = [], []
    print(f"CPU: {cpu_name()}")
    with tempfile.TemporaryDirectory() as scratch:
        for _ in range(args.repeats):  # interleaved, so both see the same machine load
            baseline.append(timed([sys.executable, "-c", "import orlcli.cli.app"]))
            times.append(timed([*orl(), "report", str(args.run_dir), "--out", scratch]))
        median, base = statistics.median(times), statistics.median(baseline)
        print(f"orl report {args.run_dir} (html, md, pdf), {args.repeats} runs:")
        print(f"  baseline (start and import the CLI): median {base:.2f} s")
        print(f"  ours: median {median:.2f} s, min {min(times):.2f} s, max {max(times):.2f} s")
        print(f"  ratio ours / baseline: {median / base:.1f}")
        print(f"  target <= {TARGET_S:g} s: {'met' if median <= TARGET_S else 'MISSED'}")

        from orlcli.report import write_report
        from orlcli.report.reader import read_report

        started = time.perf_counter()
        read_report(args.run_dir)
        print(f"  in process: reading the run {time.perf_counter() - started:.3f} s", end="")
        for kind in ("html", "md", "pdf"):
            started = time.perf_counter()
            write_report(args.run_dir, scratch, [kind])
            print(f", {kind} {time.perf_counter() - started:.3f} s", end="")
        print()
    return 0 if median <= TARGET_S else 1


if __name__ == "__main__":
    sys.exit(main())
