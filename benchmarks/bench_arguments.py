"""What the argument-checking layer costs a call, inside the package and from outside.

A call from a freeswing module skips the checks (its values were checked where they
entered) and pays only the wrapper's caller test; a call from a user's program checks
every annotated argument. Printed side by side with the bare function, as ratios.

    python benchmarks/bench_arguments.py
"""

import timeit

import numpy as np

from freeswing.systems import dynamics


def main() -> None:
    rows = []
    for name, args in [
        ("determinant", (np.eye(3),)),
        ("pseudoinverse_factors", (np.eye(2, 3),)),
        ("singularity_measure", (np.eye(2, 3),)),
    ]:
        checked = getattr(dynamics, name)
        namespace = {"__name__": "freeswing.bench", "f": checked, "g": checked.__wrapped__}
        namespace["args"] = args
        outer = {"__name__": "__main__", "f": checked, "args": args}  # a user's program
        exec("def inside():\n    return f(*args)\ndef bare():\n    return g(*args)\n", namespace)
        number = 100_000
        bare = min(timeit.repeat(namespace["bare"], number=number, repeat=5)) / number
        inside = min(timeit.repeat(namespace["inside"], number=number, repeat=5)) / number
        outside = timeit.repeat("f(*args)", number=number // 10, repeat=5, globals=outer)
        outside = min(outside)
        outside /= number // 10
        rows.append((name, bare, inside, outside))
    header = ("bare us", "inside us", "x bare", "outside us", "x bare")
    widths = (8, 10, 7, 11, 7)
    print(f"{'function':24} " + " ".join(f"{h:>{w}}" for h, w in zip(header, widths, strict=True)))
    for name, bare, inside, outside in rows:
        print(
            f"{name:24} {bare * 1e6:8.2f} {inside * 1e6:10.2f} {inside / bare:7.2f} "
            f"{outside * 1e6:11.2f} {outside / bare:7.2f}"
        )


if __name__ == "__main__":
    main()
