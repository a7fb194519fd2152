"""ADAPTIVE's turn pull (adaptive.turn_tension_n) on and off, on cases off the robustness matrix (600 s batch
runs, both estimators): `python benchmarks/turn_tension_check.py` (docs/perf/controller.md, fourteenth round)."""
from concurrent.futures import ProcessPoolExecutor

from kite_tools.batch import run

CASES = [('GR 2.5, 24', 'thesis-6.4c', ['wind.speed_mps=24', 'winch.gear_ratio=2.5']),
         ('Spirit 28', 'thesis-6.4c', ['wind.speed_mps=28', 'glider.preset=spirit100']),
         ('gear 2, 23 noise seed 7', 'thesis-6.4c',
          ['wind.speed_mps=23', 'wind.noise_psd=[0.05,0.05,0.005]', 'wind.seed=7']),
         ('chain 24', 'thesis-6.2', ['wind.speed_mps=24'])]


def one(job) -> str:
    label, scenario, overrides, turn_n, est = job
    s = run(scenario, 600.0, overrides + ['controller.mode=adaptive', f'estimator={est}',
                                          f'controller.adaptive.turn_tension_n={turn_n}']).summary
    return (f"{label:24s} {est:6s} turn {turn_n:4.0f}: {s['mean_elec_power_w']:6.1f} W c{s['cycles']:2d} "
            f"slack {s['slack_time_s']:.2f} stall {s.get('stall_time_s', 0):.2f} "
            f"<5N {s.get('tension_below_5n_s', 0):.2f} >150 {s.get('tension_above_150n_s', 0):.2f}")


if __name__ == '__main__':
    jobs = [(label, sc, ov, t, e) for label, sc, ov in CASES for e in ('kalman', 'lag') for t in (0, 12)]
    with ProcessPoolExecutor(2) as ex:
        for line in ex.map(one, jobs):
            print(line, flush=True)
