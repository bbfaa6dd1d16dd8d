"""Detection time of the saved Jiang 2011 models on real Cornell frames, one thread; prints one JSON object.

For every model ``data/models/jiang2011-*.npz`` (made by ``python -m grasplib evaluate … --save-model``, see
``grasplib.bench.MODEL_COMMAND``): median and 90th-percentile wall time of ``detect`` over the first ``N`` Cornell
frames the model can run on (depth frames for RGB-D), after one warm-up call. Absent models are listed, not timed.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from grasplib import paths  # noqa: E402
from grasplib.datasets import cornell  # noqa: E402
from grasplib.jiang2011 import VARIANTS, load  # noqa: E402

N_FRAMES = int(sys.argv[1]) if len(sys.argv) > 1 else 10


def main() -> int:
    cv2.setNumThreads(1)
    root = paths.cornell_root()
    frames = [cornell.read_frame(root, i) for i in sorted(cornell.scan(root))]
    out = {"frames_per_model": N_FRAMES, "threads": 1, "models": {}, "missing_models": []}
    for name in sorted(VARIANTS):
        path = paths.DATA / "models" / f"{name}.npz"
        if not path.is_file():
            out["missing_models"].append(paths.relative(path))
            continue
        det = load(path)
        usable = [f for f in frames if f.has_depth or not det.needs_depth][:N_FRAMES]
        det.detect(usable[0])
        times = []
        for f in usable:
            t0 = time.perf_counter()
            det.detect(f)
            times.append(1e3 * (time.perf_counter() - t0))
        out["models"][name] = {"frames": len(usable), "median_ms": round(float(np.median(times)), 1),
                               "p90_ms": round(float(np.percentile(times, 90)), 1),
                               "scale": det.config.scale, "orientations": det.config.n_orientations,
                               "top": det.config.top}
    print(json.dumps(out, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
