"""CPU speed tables for docs/performance.md, ours and the peers measured in the same run.

Run from the repository root on an otherwise idle machine:
``python benchmarks/cpu_tables.py --out docs/bench-cpu.json``; prints Markdown tables.
Each sphnumba row is the median over timed steps after a warm-up step (compilation);
SPlisHSPlasH runs through ``benchmarks/peers/splishsplash_dambreak.py``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from sphnumba.bench import bench_one, machine, table

HERE = Path(__file__).parent


#: SPlisHSPlasH's particle radius for its dam break's fluid count (its cube of 1 m on a
#: lattice of spacing 2 r)
PEER_RADIUS = {32768: 0.015, 117649: 0.01}


def peer_splishsplash(method: str, threads: int, stop_at: float,
                      n_fluid: int = 32768) -> dict | None:
    """SPlisHSPlasH on its dam break (32 768 or 117 649 fluid particles), or None if it
    cannot run here."""
    if n_fluid not in PEER_RADIUS:
        raise ValueError(f"SPlisHSPlasH's dam break is set up for {sorted(PEER_RADIUS)} "
                         f"fluid particles here, not {n_fluid}")
    cmd = [sys.executable, str(HERE / "peers" / "splishsplash_dambreak.py"), "--method", method,
           "--radius", str(PEER_RADIUS[n_fluid]), "--stop-at", str(stop_at), "--threads",
           str(threads), "--quiet"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        print(f"SPlisHSPlasH not measured: {res.stderr.strip()[-300:]}", file=sys.stderr)
        return None
    return json.loads(res.stdout.strip().splitlines()[-1])


def peer_pysph(threads: int, max_steps: int = 50) -> dict | None:
    """PySPH's dam_break_3d (80 703 fluid + 62 348 wall particles), or None."""
    cmd = [sys.executable, str(HERE / "peers" / "pysph_dambreak.py"), "--case", "dam_break_3d",
           "--max-steps", str(max_steps), "--threads", str(threads), "--quiet"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        print(f"PySPH not measured: {res.stderr.strip()[-300:]}", file=sys.stderr)
        return None
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default=None)
    ap.add_argument("--quick", action="store_true", help="fewer sizes")
    a = ap.parse_args()
    rows = []

    def add(*args, **kw):
        r = bench_one(*args, **kw)
        rows.append(r)
        print(table([r]).splitlines()[-1], flush=True)

    steps = 5 if a.quick else 10
    # 3D WCSPH, default h = 1.3 dx, the three strategies
    for n in ([3.2e4] if a.quick else [3.2e4, 2.5e5]):
        add("dam-break-3d", n, "cpu", "zsort", "float64", steps)
        add("dam-break-3d", n, "cpu", "zsort", "float32", steps)
        add("dam-break-3d", n, "cpu", "linked_list", "float64", steps, shuffle=True)
        add("dam-break-3d", n, "cpu", "linked_list", "float64", max(3, steps // 3), shuffle=True,
            reorder_every=0)
    add("dam-break-3d", 1e4, "cpu", "brute", "float64", 3)
    if not a.quick:
        add("dam-break-3d", 1e6, "cpu", "zsort", "float64", 3)
        for n in (1e4, 1e5, 1e6):
            add("dam-break-2d", n, "cpu", "zsort", "float64", steps)
    # SPlisHSPlasH's scene, with its kernel support (2 dx, h = 1.0 dx) and with ours
    for hf in (1.0, 1.3):
        add("splishsplash-dam-break-3d", 32768, "cpu", "zsort", "float64", steps, h_factor=hf)
    peers = [p for p in (peer_splishsplash("wcsph", t, 0.1) for t in (2, 1)) if p]
    if not a.quick:
        add("dam-break-3d", 8.07e4, "cpu", "zsort", "float64", steps)  # PySPH's fluid count
        peers += [p for p in (peer_pysph(2),) if p]
    info = machine()
    print(json.dumps(info))
    print(table(rows))
    for p in peers:
        print(f"{p['peer']} {p.get('version')} {p.get('method', p.get('case'))} "
              f"{p['n_fluid']} fluid particles, {p['threads']} threads: "
              f"{p['us_per_particle_step']:.3f} us per fluid particle-step")
    if a.out:
        Path(a.out).write_text(json.dumps({"machine": info, "rows": rows, "peers": peers},
                                          indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
