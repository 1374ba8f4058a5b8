"""Where the Numba step spends its time, per loop of the compiled code (a sampling profile).

Numba's code is JIT-compiled into anonymous memory, so ``perf report`` shows bare addresses and
cannot disassemble them, and a virtual machine often has no hardware counters. This script
works with what is left: it steps the settled 2,500-bead column (as in ``throughput.py``) in a
child process while ``perf record -e cpu-clock`` samples it, then has the child dump its
anonymous executable mappings (``/proc/self/maps``, ``/proc/self/mem``), disassembles them with
``objdump`` and reports, for the compiled region holding most samples, every loop (a backward
jump) with its share of the samples and its vector instructions: how the engine found that the
lane loops' masked stores cost a quarter of the step on AMD Zen (BENCHMARKS.md, "Selects instead
of branches").

Usage::

    python benchmarks/profile_step.py [--threads 1] [--seconds 15] [--annotate FILE]

``--annotate`` writes the hottest region's disassembly with the samples per instruction (a
sample lands on the instruction after a slow one). Needs ``perf`` (with ``perf_event_paranoid``
allowing the user) and ``objdump``; prints and writes nothing else.
"""

from __future__ import annotations

import argparse
import collections
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

_CHILD = """
import os, sys, time
sys.path.insert(0, {bench!r})
import columns
from granfail import Simulator
sim = Simulator.create("numba", columns.load("column_2500"), dt=columns.DT_REFERENCE, threads={threads},
                       thread_fallback=False)
sim.step(300)  # compiled and warm
print("ready", flush=True)
sys.stdin.readline()
t0 = time.perf_counter()
while time.perf_counter() - t0 < {seconds}:
    sim.step(300)
with open("/proc/self/maps") as maps, open("/proc/self/mem", "rb", 0) as mem:
    for line in maps:
        parts = line.split()
        if "x" in parts[1] and len(parts) < 6:  # executable and anonymous: JIT code
            lo, hi = (int(a, 16) for a in parts[0].split("-"))
            mem.seek(lo)
            with open(os.path.join({out!r}, f"jit_{{lo:x}}.bin"), "wb") as fh:
                fh.write(mem.read(hi - lo))
print("dumped", flush=True)
"""


#: a masked store in objdump's AT&T syntax: register, mask register, then the memory operand
_MASKED_STORE = re.compile(r"maskmov\w*\s+%[xy]mm\d+,%[xy]mm\d+,")


def _disassemble(path: Path, lo: int) -> list[tuple[int, str]]:
    text = subprocess.run(["objdump", "-D", "-b", "binary", "-m", "i386:x86-64", f"--adjust-vma={lo:#x}", str(path)],
                          capture_output=True, text=True, check=True).stdout
    rows = []
    for line in text.splitlines():
        m = re.match(r"\s*([0-9a-f]+):\t(.*)", line)
        if m:
            rows.append((int(m.group(1), 16), m.group(2).split("\t")[-1]))
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--seconds", type=float, default=15.0, help="seconds of stepping sampled")
    parser.add_argument("--annotate", type=Path, default=None, help="write the hottest region's annotated code here")
    args = parser.parse_args(argv)
    for tool in ("perf", "objdump"):
        if shutil.which(tool) is None:
            print(f"needs {tool} on PATH")
            return 1
    with tempfile.TemporaryDirectory() as tmp:
        code = _CHILD.format(bench=str(Path(__file__).resolve().parent), threads=args.threads,
                             seconds=args.seconds + 2.0, out=tmp)
        child = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        if child.stdout.readline().strip() != "ready":
            raise SystemExit("the stepping process failed to start")
        data = os.path.join(tmp, "perf.data")
        child.stdin.write("go\n")
        child.stdin.flush()
        subprocess.run(["perf", "record", "-q", "-e", "cpu-clock", "-F", "2000", "-p", str(child.pid), "-o", data,
                        "--", "sleep", str(args.seconds)], check=True, capture_output=True)
        if child.stdout.readline().strip() != "dumped":
            raise SystemExit("the stepping process failed to dump its code")
        child.wait()
        script = subprocess.run(["perf", "script", "-i", data, "-F", "ip"], capture_output=True, text=True, check=True)
        samples = collections.Counter(int(ip, 16) for ip in script.stdout.split())
        total = sum(samples.values())
        regions = []
        for f in Path(tmp).glob("jit_*.bin"):
            lo = int(f.stem.split("_")[1], 16)
            regions.append((lo, lo + f.stat().st_size, f))
        per_region = collections.Counter()
        for ip, c in samples.items():
            for lo, hi, f in regions:
                if lo <= ip < hi:
                    per_region[(lo, f)] += c
                    break
        in_jit = sum(per_region.values())
        print(f"{total} samples, {100 * in_jit / max(total, 1):.1f} % in JIT code")
        if not per_region:
            return 1
        for (lo, f), c in per_region.most_common(4):
            print(f"  region {lo:#x}: {100 * c / total:.1f} %")
        (lo, f), _ = per_region.most_common(1)[0]
        rows = _disassemble(f, lo)
        counts = [samples.get(a, 0) for a, _ in rows]
        if args.annotate is not None:
            args.annotate.write_text("\n".join(f"{a - lo:7d} {c:6d}  {t}" for (a, t), c in zip(rows, counts)) + "\n")
        print("\nloops of the hottest region (offset range, instructions, share of all samples):")
        index = {a: k for k, (a, _) in enumerate(rows)}
        for k, (a, t) in enumerate(rows):
            m = re.match(r"j\w+\s+0x([0-9a-f]+)", t)
            target = int(m.group(1), 16) if m else None
            if target is None or target >= a or target not in index:
                continue
            body = range(index[target], k + 1)
            share = sum(counts[q] for q in body) / total
            if share < 0.01:
                continue
            text = [rows[q][1] for q in body]
            print(f"  {target - lo:6d}-{a - lo:6d} {len(body):5d} instr {100 * share:5.1f} %  "
                  f"packed sqrt {sum('sqrtpd' in x for x in text)}, "
                  f"masked stores {sum(bool(_MASKED_STORE.search(x)) for x in text)}, "
                  f"ymm {sum('ymm' in x for x in text)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
