"""Identify the model-error tunings of the shipped wells and store them in mpdlib/wells/tuning.json.

    .venv/bin/python tools/identify_tuning.py [well ...]      (default: every shipped well)

For each well and each of its systems, runs :func:`mpdlib.studies.tuning.identify`
for ``bias`` (covariance matching) and ``flow_bias`` (maximum likelihood) on the
training runs of :data:`mpdlib.studies.tuning.TRAIN` (seeds
:data:`~mpdlib.studies.tuning.TRAIN_SEEDS`) and writes the values with the
well's key; a study of a well whose key differs (changed fields) identifies
again when it runs.
"""

import json
import os
import sys
import time

from mpdlib.params import SYSTEMS
from mpdlib.studies import tuning
from mpdlib.studies.estimation import StudyConfig
from mpdlib.wells.load import load_well, shipped


def main(names):
    table = {}
    if os.path.exists(tuning.STORE):
        with open(tuning.STORE) as f:
            table = json.load(f)
    for name in names or shipped():
        spec = load_well(name)
        models = (tuning.TRAIN["design_model"],)
        entry = {"well_key": spec.key(events=False), "train": {**tuning.TRAIN, "seeds": list(tuning.TRAIN_SEEDS)}}
        for system in SYSTEMS:
            if spec.system not in (None, system):
                continue
            cache = {}
            entry[system] = {}
            for design_model in models:
                cfg = StudyConfig.from_params(system=system, plant="wellsim", well=name, design_model=design_model)
                for method in ("bias", "flow_bias"):
                    t0 = time.perf_counter()
                    key = tuning.store_key(method, design_model)
                    entry[system][key] = tuning.identify(cfg, method, cache=cache, design_model=design_model)
                    print(f"{name} {system} {key}: {entry[system][key]} ({time.perf_counter() - t0:.0f} s)",
                          flush=True)
        table[name] = entry
        with open(tuning.STORE, "w") as f:
            json.dump(table, f, indent=1, sort_keys=True)
            f.write("\n")


if __name__ == "__main__":
    main(sys.argv[1:])
