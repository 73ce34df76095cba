#!/usr/bin/env python3
"""Wall time per ES generation on K cores, from costs measured here.

    scripts/mpi-model.py [--episode S] [--straggler F] [--latency S] [--bandwidth B]

The model (docs/distributed.md explains it):

    T(K) = (ceil(P / K) + ceil(E / K)) * t_episode * straggler + 2 * x(K)
    x(K) = ceil(log2 K) * latency + 16 * P / bandwidth

- A generation ends at a barrier: every rank waits for the slowest share,
  so the population P and the E evaluation episodes come in whole episodes
  per rank, ceil(P / K). Past K = P each rank has one episode and T stops
  falling: the floor is two episodes (a candidate and an evaluation).
- `straggler` >= 1 scales the episode term for the slowest rank's share
  (K > 1)
  (measured at K = 2 by scripts/bench-mpi.sh as 1 + waiting / working).
  It grows with K on a real cluster (the slowest of K episodes), so the
  large-K rows are optimistic by about that much.
- x(K) is one all-gather of (status, return) pairs, 16 bytes per candidate,
  twice per generation (population and evaluation): a latency-bound tree
  of ceil(log2 K) steps plus the bytes. Only seeds and returns cross the
  network; the parameters never do.

Defaults: t_episode and straggler measured on the development machine
(2 cores) by `scripts/bench-mpi.sh 3`; latency 50 us per step (Ethernet;
InfiniBand is ~2 us) and 1 GB/s, which are assumptions, not measurements.
"""

import argparse
import math


def generation_seconds(k, population, evals, args):
    episodes = math.ceil(population / k) + math.ceil(evals / k)
    if k == 1:
        return episodes * args.episode
    exchange = math.ceil(math.log2(k)) * args.latency + 16 * population / args.bandwidth
    return episodes * args.episode * args.straggler + 2 * exchange


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--episode", type=float, default=0.0823, help="seconds per 1000-step episode on one core")
    p.add_argument("--straggler", type=float, default=1.10, help="slowest rank's share over the mean")
    p.add_argument("--latency", type=float, default=50e-6, help="seconds per step of the all-gather tree")
    p.add_argument("--bandwidth", type=float, default=1e9, help="bytes per second")
    p.add_argument("--evals", type=int, default=10, help="evaluation episodes per generation")
    p.add_argument("--budget", type=float, default=5e7, help="environment steps of a run (the paper's: 5e7)")
    args = p.parse_args()

    print("| cores K | population | s per generation | speed-up over 1 core | exchange share | 5e7 steps take |")
    print("|---|---|---|---|---|---|")
    for population in (256, 1440):
        one = generation_seconds(1, population, args.evals, args)
        generations = args.budget / (population * 1000)
        for k in (1, 32, 256, 1440):
            t = generation_seconds(k, population, args.evals, args)
            work = (math.ceil(population / k) + math.ceil(args.evals / k)) * args.episode
            exchange = t - work * (args.straggler if k > 1 else 1.0)
            print(
                f"| {k} | {population} | {t:.3f} | {one / t:.0f}x | {100 * exchange / t:.2f} % "
                f"| {generations * t / 60:.1f} min |"
            )
    # The paper's budget (population 256) in 5 minutes: the fewest cores.
    generations = args.budget / (256 * 1000)
    need = next(k for k in range(1, 100000) if generations * generation_seconds(k, 256, args.evals, args) <= 300)
    floor = generations * generation_seconds(10**6, 256, args.evals, args)
    print()
    print(
        f"Population 256, 5e7 steps = {generations:.0f} generations: done in 5 minutes from K = {need} cores "
        f"({generations * generation_seconds(need, 256, args.evals, args) / 60:.1f} min). "
        f"Past K = 256 the generation barrier holds it at {floor / 60:.2f} min (one candidate and one "
        f"evaluation episode per rank per generation)."
    )


if __name__ == "__main__":
    main()
