#!/usr/bin/env python3
"""Concatenate several runs' episodes.csv into one, for paired differences across runs.

    tools/merge_runs.py OUT_DIR RUN_DIR[:SUFFIX] ...

Every experiment id of RUN_DIR gets SUFFIX appended (e.g. `runs/a:/park` turns `B+park`
into `B+park/park`), so that tools/window_success.py OUT_DIR --pair A:B/park compares
experiments of different runs. Pairing is by replication index: it is meaningful only
for runs with the same run seed (`--seed`, default 1), whose replication r faces the same
beetles whatever the experiment. Reads only episodes.csv; the standard library only.
"""
import csv, os, sys

def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    writer = None
    with open(os.path.join(out, "episodes.csv"), "w", newline="") as f:
        for spec in sys.argv[2:]:
            run, _, suffix = spec.partition(":")
            with open(os.path.join(run, "episodes.csv")) as src:
                for row in csv.DictReader(src):
                    row["experiment"] += suffix
                    if writer is None:
                        writer = csv.DictWriter(f, fieldnames=list(row))
                        writer.writeheader()
                    writer.writerow(row)

if __name__ == "__main__":
    main()
