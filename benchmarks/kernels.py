"""Kernel throughput, Taichi against numpy (medians of repeats; compilation apart).

    python benchmarks/kernels.py [--batches 1,16,256,4096] [--repeats 5]

The same table is printed by `explore bench`.
"""

import argparse

from mazex.kernels.bench import format_table, kernel_throughput


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batches", default="1,16,256,4096")
    ap.add_argument("--size", type=int, default=31)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    batches = tuple(int(b) for b in args.batches.split(","))
    print(format_table(kernel_throughput(batches, args.size, repeats=args.repeats)))


if __name__ == "__main__":
    main()
