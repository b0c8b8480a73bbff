"""Print benchmark JSON files (from ``sphnumba bench --json``) as compact Markdown tables.

    python benchmarks/to_markdown.py FILE.json [FILE.json ...]
"""

from __future__ import annotations

import json
import sys

COLS = [("n_fluid", "fluid", "{:,}"), ("n_wall", "wall", "{:,}"), ("solver", "solver", "{}"),
        ("backend", "backend", "{}"), ("dtype", "dtype", "{}"),
        ("ms_per_step", "ms/step", "{:.3g}"), ("updates_per_s", "updates/s", "{:.3g}"),
        ("steps_per_s", "steps/s", "{:.0f}"), ("iterations", "iter", "{:.0f}"),
        ("dt", "dt [s]", "{:.2e}"), ("ms_per_sim_s", "ms per sim. s", "{:.3g}"),
        ("ms_keys", "keys", "{:.3f}"), ("ms_sort", "sort+ranges", "{:.3f}"),
        ("ms_reorder", "reorder", "{:.3f}"), ("ms_density", "density", "{:.3f}"),
        ("ms_wall_pressure", "wall p", "{:.3f}"), ("ms_forces", "forces", "{:.3f}"),
        ("ms_pressure", "pressure solve", "{:.3f}"), ("ms_integrate", "integrate", "{:.3f}"),
        ("sort_share", "sort share", "{:.1%}"), ("first_step_s", "first step [s]", "{:.3f}"),
        ("setup_s", "setup [s]", "{:.2f}"),
        ("bytes_per_fluid_particle", "GPU B/fluid particle", "{:.0f}")]


def fmt(spec: str, v) -> str:
    if v is None:
        return "-"
    try:
        return spec.format(v)
    except (ValueError, TypeError):
        return str(v)


def main() -> None:
    for path in sys.argv[1:]:
        d = json.load(open(path))
        rows = d["rows"] if isinstance(d, dict) else d
        m = d.get("machine", {}) if isinstance(d, dict) else {}
        print(f"{rows[0]['case']} ({path.split('/')[-1]}; {m.get('gpu', m.get('cpu', ''))}, "
              f"{m.get('threads', '?')} CPU threads, numba {m.get('numba', '?')}, numba-cuda "
              f"{m.get('numba_cuda', '-')}, h = {rows[0]['h_over_dx']} dx)\n")
        print("| " + " | ".join(c[1] for c in COLS) + " |")
        print("|" + "---|" * len(COLS))
        for r in rows:
            print("| " + " | ".join(fmt(c[2], r.get(c[0])) for c in COLS) + " |")
        print()


if __name__ == "__main__":
    main()
