"""Compare the per-run datasets of two folders of histories, bit for bit.

Usage: python compare_histories.py OLD_DIR NEW_DIR
Every dataset under runs/<i>/ (trials, trial_arrays, snapshots, trajectories)
of each OLD history must exist in the NEW one with the same dtype, shape and
bytes; NEW may add datasets, which are listed.  Prints one line per history.
"""
import argparse
import sys
from pathlib import Path

import h5py


def datasets(f):
    out = {}
    def take(name, obj):
        if isinstance(obj, h5py.Dataset) and name.startswith("runs/"):
            out[name] = obj[()]
    f.visititems(take)
    return out


def main(old_dir, new_dir):
    bad = 0
    for old in sorted(Path(old_dir).glob("*.h5")):
        new = Path(new_dir) / old.name
        with h5py.File(old, "r") as a, h5py.File(new, "r") as b:
            da, db = datasets(a), datasets(b)
            diff = [k for k in da if k not in db or da[k].dtype != db[k].dtype or da[k].shape != db[k].shape
                    or da[k].tobytes() != db[k].tobytes()]
            added = sorted(set(db) - set(da))
            oa = a.attrs.get("optimal_time")
            ob = b.attrs.get("optimal_time")
        status = "identical" if not diff else f"DIFFERENT: {diff[:5]}"
        bad += bool(diff)
        print(f"{old.name}: {len(da)} datasets {status}; added {len(added)} {added[:4]}; optimal_time {oa!r} -> {ob!r}")
    return 1 if bad else 0


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("old_dir", metavar="OLD_DIR")
    ap.add_argument("new_dir", metavar="NEW_DIR")
    args = ap.parse_args()
    sys.exit(main(args.old_dir, args.new_dir))
