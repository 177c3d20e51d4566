"""The rest snap's cost and gain: training iterations and control periods with ``network.drive.rest_snap_mv``
off and on (its "auto" is on with the conjunctive layout), on the same stimuli, taking turns.

    python benchmarks/rest_snap.py [--sizes 4dof-conjunctive,7dof-conjunctive] [--snaps false,0.001]
                                   [--iterations 800] [--rounds 3]

For each of ``dmsnn bench``'s sizes: ms per 80 ms training iteration (the snaps' simulators take turns in chunks
of the stimuli, as in the bench), the inputs still moving at the end, and the control period without and with
online learning after that training, each the least of ``--rounds`` rounds in which the snaps take turns (as the
bench does, with 200 periods a round): :func:`variants.compare` with the snaps as its variants.
"""

from __future__ import annotations

import argparse

from variants import compare


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="4dof-conjunctive,7dof-conjunctive", help="of dmsnn bench's sizes")
    parser.add_argument("--snaps", default="false,0.001", help="network.drive.rest_snap_mv (false: off)")
    parser.add_argument("--iterations", type=int, default=800)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    snaps = [(f"rest_snap_mv={snap}", (f"network.drive.rest_snap_mv={snap}",)) for snap in args.snaps.split(",")]
    for size in args.sizes.split(","):
        compare(size, snaps, args.iterations, args.rounds)


if __name__ == "__main__":
    main()
