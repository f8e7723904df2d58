"""Write README's Performance table from ``results/bench/summary.json`` (no hand-copied numbers).

``python -m bench.perf_table [--summary PATH] [--readme PATH] [--check]`` replaces the lines
between ``<!-- perf-table:start -->`` and ``<!-- perf-table:end -->`` of the README with a
Markdown table built from the summary of one ``make bench`` run; ``--check`` only reports
whether the README is up to date (exit 1 if not).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
START, END = "<!-- perf-table:start -->", "<!-- perf-table:end -->"
#: ``figures_s`` of the last round's ``make bench`` (numpy backend), the baseline of issue 12
PREVIOUS_FIGURES_S = 523.83


def _f(x, nd: int = 2) -> str:
    if x is None:
        return "n/a"
    return f"{x:,.{nd}f}" if abs(x) < 1e4 else f"{x:,.0f}"


def _parts(parts: dict | None, nd: int, scale: float = 1.0) -> str:
    """'plan 120, truth 20, ...' of a ``cycle_*parts_us`` entry (in ``scale`` x us)."""
    if not parts:
        return "parts not measured"
    return ", ".join(f"{k.replace('_', '+')} {_f(v * scale, nd if scale == 1 else 1)}"
                     for k, v in parts.items())


def _met(s: dict, key: str) -> str:
    t = s.get("targets", {}).get(key)
    return "n/a" if t is None else ("yes" if t["met"] else "no")


def table(s: dict) -> str:
    """The Markdown table (one row per target, then the scaling rows) of summary ``s``."""
    ent, plan = s["entropy_ms"], s["plan_ms"]
    e10 = s["entropy_numba"]["10000"]
    peers = {k: v for k, v in s["peers_pf_step_us"].items() if v is not None}
    peer_txt = ", ".join(f"{k} {_f(v, 0)}" for k, v in peers.items()) or "peers not run"
    load = s.get("machine", {}).get("loadavg_at_start") or s.get("loadavg_start")
    rows = [
        ("one closed-loop cycle, N = 250, M = 30, 6 actions, H = 10 (`cycle_ms`)",
         f"{_f(s['cycle_ms'], 3)} ms (numpy backend {_f(s['cycle_ms_numpy'], 3)}; "
         f"{_parts(s.get('cycle_parts_us'), 0)} us)",
         "<= 0.25 ms", _met(s, "cycle_ms")),
        ("the same cycle, N = 10,000, M = 1,000 (`cycle_ms_n10000`)",
         f"{_f(s['cycle_ms_n10000'], 1)} ms ({_parts(s.get('cycle_n10000_parts_us'), 0, 1e-3)}"
         " ms)", "<= 20 ms", _met(s, "cycle_ms_n10000")),
        ("filter step, N = 250 (`pf_step_us`)",
         f"{_f(s['pf_step_us'], 1)} us (numpy {_f(s['pf_step_us_numpy'], 0)}; {peer_txt})",
         "<= half the fastest peer", _met(s, "pf_step_us")),
        ("Boers entropy, N = 10,000 (`entropy_ms['10000']`)",
         f"{_f(ent['10000'], 1)} ms ({e10['pairs'] / 1e6:.2f} M pairs visited, "
         f"{e10['pairs_within_r'] / 1e6:.2f} M within 7 sigma, "
         f"{_f(e10['ns_per_pair_cpu'], 1)} ns CPU per visited pair)",
         "<= 5 ms", _met(s, "entropy_ms.10000")),
        ("paper-size episodes, w_h = 5, run_sweep (`episodes_per_s`)",
         f"{_f(s['episodes_per_s'], 2)} /s on {s['episodes_n_jobs']} cores "
         f"({_f(s.get('episodes_per_s_1job'), 2)} /s on one, "
         f"{_f(s.get('episode_ms_per_step_1job'), 3)} ms per step: the two cores deliver "
         f"{_f(s.get('parallel_speedup'), 2)}x one)",
         ">= 10 /s", _met(s, "episodes_per_s")),
        ("first-call JIT compile, fresh cache (`jit_compile_s`)",
         f"{_f(s.get('jit_compile_s'), 1)} s (cache load {_f(s.get('jit_cached_load_s'), 2)} s)",
         "reported", _met(s, "jit_compile_s")),
        ("naive loop transcription of the cycle (`naive_cycle_ms`)",
         f"{_f(s['naive_cycle_ms'], 0)} ms, {_f(s['naive_speedup'], 0)}x the numpy cycle",
         ">= 20x", _met(s, "naive_cycle_ms")),
        ("one planning step M = 30 / 1,000 / 3,000 (`plan_ms`)",
         " / ".join(f"{_f(plan[k], 2)}" for k in ("30", "1000", "3000") if k in plan) + " ms",
         "M = 1,000 <= 100 ms", _met(s, "plan_ms.1000")),
        ("Boers entropy N = 250 / 1,000 / 100,000 (`entropy_ms`)",
         " / ".join(f"{_f(ent[k], 2)}" for k in ("250", "1000", "100000") if k in ent)
         + f" ms; fitted exponent {_f(s['entropy_fit_exponent']['numba'], 2)}, "
           f"t / (N log N) at 100,000 vs 1,000: {_f(s['entropy_nlogn_ratio'], 2)}",
         "scaling reported", "n/a"),
        ("`make figures` (`figures_s`)", f"{_f(s['figures_s'], 0)} s",
         f"faster than the last round's {_f(PREVIOUS_FIGURES_S, 0)} s",
         "n/a" if s["figures_s"] is None else
         ("yes" if s["figures_s"] < PREVIOUS_FIGURES_S else "no")),
    ]
    out = ["| quantity (`summary.json` key) | measured | target | met |", "|---|---|---|---|"]
    out += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    out.append("")
    out.append(f"One `make bench` run, numba {s.get('numba', '?')}, load average at the start "
               f"{', '.join(f'{x:.2f}' for x in load) if load else 'n/a'} on "
               f"{s.get('machine', {}).get('cpu_count', '?')} cores.")
    return "\n".join(out)


def update(readme: Path, summary: Path, check: bool = False) -> bool:
    """Rewrite (or, with ``check``, compare) the table; return whether it was up to date."""
    text = readme.read_text()
    if START not in text or END not in text:
        raise ValueError(f"{readme} has no {START!r} ... {END!r} block")
    head, rest = text.split(START, 1)
    _, tail = rest.split(END, 1)
    new = f"{head}{START}\n{table(json.loads(summary.read_text()))}\n{END}{tail}"
    if new == text:
        return True
    if not check:
        readme.write_text(new)
    return False


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--summary", default=str(ROOT / "results" / "bench" / "summary.json"))
    ap.add_argument("--readme", default=str(ROOT / "README.md"))
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    ok = update(Path(args.readme), Path(args.summary), check=args.check)
    if args.check and not ok:
        print("README's performance table is out of date: python -m bench.perf_table")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
