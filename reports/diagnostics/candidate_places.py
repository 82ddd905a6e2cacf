"""Where on the objects a set's contact candidates lie: below the seat (on a chair, the legs), on
upward faces, how high and how far out; one line per asset set, so two candidate sources compare.

    python reports/diagnostics/candidate_places.py ROOT [ROOT ...] [--sets chairs-procedural chairs-ikea-style]

Why: the candidate-source ablation (``chair-candidates-uniform``) changes only where the points
are, so reading its outcome needs that picture: the grasp-candidate algorithm favours bars (chair
legs) and thin edges, uniform sampling spreads points by area, so broad faces (the seat top, the
backrest) get more of them. Heights are in the frame of the body a point lies on (a chair has one
body, at its feet); "below seat" counts points more than 3 cm under the seat's height, over the
objects that have a ``seat_height`` parameter (the "seated" column; a side table has none).
"""
import argparse
from pathlib import Path

import numpy as np

from cgx.assets.library import list_sets, load_set
from cgx.errors import CgxError

UPWARD = 0.7  # |n_z| over this: a face looking up (a seat top), not a side
BELOW_SEAT_M = 0.03

ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
ap.add_argument("roots", nargs="+", help="asset roots, e.g. assets assets/contacts-uniform")
ap.add_argument("--sets", nargs="+", default=["chairs-procedural", "chairs-ikea-style"],
                help="sets to read under each root (default: the two chair sets)")
args = ap.parse_args()

print(f"{'root':<28} {'set':<20} {'objects':>7} {'points':>6} {'seated':>6} {'below seat':>10} "
      f"{'upward':>7} "
      f"{'height m':>8} {'out m':>6}")
for root in args.roots:
    built = {m["set"] for m in list_sets(root)}
    for name in args.sets:
        if name not in built:
            raise SystemExit(f"{root}: no asset set {name!r} (built here: {', '.join(sorted(built)) or 'none'})")
        try:
            objects = load_set(root, name)
        except CgxError as err:
            raise SystemExit(str(err)) from None
        pts = np.concatenate([o.points for o in objects])
        nrm = np.concatenate([o.normals for o in objects])
        seats = [o for o in objects if "seat_height" in o.meta.get("params", {})]
        below = "-"
        if seats:
            under = np.concatenate([o.points[:, 2] < o.meta["params"]["seat_height"] - BELOW_SEAT_M
                                    for o in seats])
            below = f"{100 * under.mean():.0f} %"
        upward = 100 * np.mean(np.abs(nrm[:, 2]) > UPWARD)
        print(f"{str(root):<28} {name:<20} {len(objects):>7} {len(pts):>6} {len(seats):>6} {below:>10} {upward:>5.0f} % "
              f"{pts[:, 2].mean():>8.2f} {np.linalg.norm(pts[:, :2], axis=1).mean():>6.2f}")
