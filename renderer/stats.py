"""Render statistics: the counter layout the kernels fill (one row per image row, summed
afterwards, so no two threads ever write one counter) and POV-Ray-like reporting."""

from __future__ import annotations

import json

import numpy as np

from renderer.shapes import KIND_NAMES, N_KINDS

# Counter columns.
C_SAMPLES = 0          # camera samples (= camera rays)
C_SHADOW = 1           # shadow rays: one per light sample (with interior fade, per crossing)
C_REFLECTED = 2
C_REFRACTED = 3
C_TRANSMITTED = 4      # equal-ior pass-throughs ("continued" rays, no trace level used)
C_TIR = 5              # total internal reflections
C_ADC_CUT = 6          # rays cut by the adc_bailout weight
C_DEPTH_CUT = 7        # rays refused at max_trace_level (black)
C_MAX_LEVEL = 8        # deepest trace level reached (a max, not a sum)
C_NAN = 9              # samples that came out NaN or infinite (replaced by black)
C_STACK_FULL = 10      # secondary rays dropped because the ray stack was full
C_BVH_NODES = 11       # BVH nodes visited
C_SHADOW_CACHED = 12   # shadow rays blocked by the item that blocked their light's last one
C_TESTS = 13           # + kind: intersection tests by primitive kind
C_HITS = C_TESTS + N_KINDS  # + kind: tests that found a hit in range
N_COUNTERS = C_HITS + N_KINDS


def summarize(counters: np.ndarray) -> dict:
    """Sum per-row counters into a plain dict."""
    c = counters.sum(axis=0) if counters.ndim == 2 else counters
    level = int(counters[:, C_MAX_LEVEL].max()) if counters.ndim == 2 and len(counters) else 0
    return {
        "samples": int(c[C_SAMPLES]),
        "rays": {
            "camera": int(c[C_SAMPLES]),
            "shadow": int(c[C_SHADOW]),
            "reflected": int(c[C_REFLECTED]),
            "refracted": int(c[C_REFRACTED]),
            "transmitted": int(c[C_TRANSMITTED]),
            "total_internal_reflections": int(c[C_TIR]),
        },
        "tests": {k: int(c[C_TESTS + i]) for i, k in enumerate(KIND_NAMES) if c[C_TESTS + i]},
        "hits": {k: int(c[C_HITS + i]) for i, k in enumerate(KIND_NAMES) if c[C_TESTS + i]},
        "bvh_nodes_visited": int(c[C_BVH_NODES]),
        "shadow_cache_hits": int(c[C_SHADOW_CACHED]),
        "deepest_level": level,
        "adc_bailout_cuts": int(c[C_ADC_CUT]),
        "max_trace_level_cuts": int(c[C_DEPTH_CUT]),
        "stack_overflows": int(c[C_STACK_FULL]),
        "nan_samples": int(c[C_NAN]),
    }


def format_table(stats: dict) -> str:
    """A POV-Ray-like statistics table."""
    lines = []
    w = stats.get("width", 0)
    h = stats.get("height", 0)
    rule = "-" * 62
    lines.append(rule)
    lines.append(f"Render statistics ({w}x{h})")
    lines.append(rule)
    lines.append(f"{'Pixels:':<28}{w * h:>14,}   Samples: {stats['samples']:>12,}")
    if "features" in stats:
        lines.append(f"Features compiled in: {', '.join(stats['features']) or '(none)'}")
    if "kernel" in stats:
        how = "compiled now" if stats.get("kernel_compiled") else "from the kernel cache"
        lines.append(f"Kernel: {stats['kernel']} ({how})")
    if stats.get("process") == "warm server":
        lines.append("Run in a warm server's child (start-up already paid; lang/warm.py)")
    if stats.get("band_rows"):
        lines.append(f"Streamed to the file in bands of {stats['band_rows']:,} rows")
    lines.append(rule)
    lines.append(f"{'Primitive':<20}{'Tests':>16}{'Hits':>16}{'Hit %':>9}")
    for k, t in stats["tests"].items():
        hits = stats["hits"].get(k, 0)
        lines.append(f"{k:<20}{t:>16,}{hits:>16,}{100.0 * hits / max(t, 1):>8.2f}%")
    lines.append(f"{'BVH nodes visited':<20}{stats['bvh_nodes_visited']:>16,}")
    lines.append(rule)
    rays = stats["rays"]
    for k, v in rays.items():
        label = ("Total internal reflections:" if k == "total_internal_reflections"
                 else k.capitalize() + " rays:")
        lines.append(f"{label:<34}{v:>16,}")
    total = sum(v for k, v in rays.items() if k != "total_internal_reflections")
    lines.append(f"{'Rays total:':<34}{total:>16,}")
    if stats.get("shadow_cache_hits"):
        lines.append(f"{'Shadow rays blocked, cache hits:':<34}{stats['shadow_cache_hits']:>16,}")
    lines.append(f"{'Deepest trace level:':<34}{stats['deepest_level']:>16}")
    lines.append(f"{'Rays cut by adc_bailout:':<34}{stats['adc_bailout_cuts']:>16,}")
    lines.append(f"{'Rays refused at max_trace_level:':<34}{stats['max_trace_level_cuts']:>16,}")
    lines.append(f"{'NaN or infinite samples:':<34}{stats['nan_samples']:>16,}")
    for key, label in (("nonfinite_values", "Non-finite values, set to 0/max:"),
                       ("clamped_values", "Values clamped to float32:")):
        if stats.get(key):
            lines.append(f"{label:<34}{stats[key]:>16,}")
    if stats.get("stack_overflows"):
        lines.append(f"{'Rays dropped, stack full:':<34}{stats['stack_overflows']:>16,}")
    if "times" in stats:
        lines.append(rule)
        for k, v in stats["times"].items():
            lines.append(f"{'Time ' + k + ':':<34}{v:>15.3f}s")
        if stats["times"].get("render"):
            rate = total / stats["times"]["render"]
            lines.append(f"{'Rays per second (render):':<34}{rate:>16,.0f}")
    lines.append(rule)
    return "\n".join(lines)


def to_json(stats: dict) -> str:
    return json.dumps(stats, indent=2, sort_keys=True)
