"""How does the coverage radius change connectivity for each router? One
sweep, on Ray (a local cluster by default; on a real cluster, start Ray on
each machine and pass --address), with bootstrap 95 % intervals of the mean.

    pip install "./python[ray]"
    python python/examples/ray_sweep.py [--address auto] [--count 20]
"""

import argparse

import numpy as np

import skyrelay


def bootstrap_ci(values, rng, n=2000):
    values = np.asarray(values)
    means = rng.choice(values, size=(n, len(values))).mean(axis=1)
    return np.percentile(means, [2.5, 97.5])


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--address", default=None, help="a Ray cluster's address (default: start a local one)")
    parser.add_argument("--count", type=int, default=20, help="generated scenarios")
    parser.add_argument("--backend", default="ray", choices=["ray", "local"])
    args = parser.parse_args()
    if args.backend == "ray":
        import ray

        ray.init(address=args.address, include_dashboard=False)
    scenarios = skyrelay.generate(args.count, seed=2)
    radii = [0.8, 1.0, 1.2]
    records = skyrelay.sweep(scenarios, ["potential", "centroid", "lspi"], {"router.coverage_radius": radii},
                             backend=args.backend)
    rng = np.random.default_rng(0)
    print(f"{'router':>10} {'radius':>6} {'connected':>10} {'95 % CI':>18}")
    for router in ["potential", "centroid", "lspi"]:
        for r in radii:
            cf = [x["connected_fraction"] for x in records if x["router"] == router and x["router.coverage_radius"] == r]
            lo, hi = bootstrap_ci(cf, rng)
            print(f"{router:>10} {r:>6} {np.mean(cf):>10.4f}   [{lo:.4f}, {hi:.4f}]")


if __name__ == "__main__":
    main()
