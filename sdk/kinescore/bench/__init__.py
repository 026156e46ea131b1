"""Benchmarks, all of them, behind `kinescore bench {speed,accuracy,latency,real}` (kinescore.bench.cli).

speed and accuracy measure the filter (scripted sessions), latency the live service over Zenoh, real
the repetition detector and the ROM on real recordings (UI-PRMD, KERAAL). The package comes after
every step of the pipeline and may use any of them; nothing in the pipeline imports it.

The defaults the command line shows live here, so that `kinescore bench --help` needs no numpy.
"""

# bench latency: the session counts tried, in order (each level held `--step-s` seconds).
RAMP: tuple[int, ...] = (10, 20, 30, 40, 50, 60, 70, 80, 100, 120, 150, 200)
# bench real: the kinds of continuous session built from UI-PRMD repetitions (kinescore.bench.real).
KINDS: tuple[str, ...] = ("back_to_back", "rests", "mid_start", "hold", "mixed")
