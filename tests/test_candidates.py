"""The candidate sampler is simulator-free: offline detectors that draw candidates never import PyBullet."""

import subprocess
import sys

from grasplib import paths

SCRIPT = """
import sys
import numpy as np
from grasplib import candidates
from grasplib.baselines import RandomCandidate
from grasplib.camera import KINECT_V1
from grasplib.frame import Frame

depth = np.full((120, 160), 0.7, np.float32)
depth[40:80, 60:100] = 0.65
rgb = np.zeros((120, 160, 3), np.uint8)
frame = Frame(rgb=rgb, depth=depth, K=KINECT_V1, background=Frame(rgb=rgb, depth=np.full_like(depth, 0.7), K=KINECT_V1),
              meta={"seed": 1})
ids = (depth < 0.69).astype(np.int32)
found = candidates.sample_candidates(depth, ids, KINECT_V1, np.random.default_rng(0),
                                     candidates.CandidateConfig(min_pixels=30))
detections = RandomCandidate(seed=3).detect(frame)
print(len(found) > 0, len(detections) > 0, sorted(m for m in sys.modules if m.split(".")[0] == "pybullet"))
"""


def test_sampling_candidates_and_the_random_candidate_detector_do_not_import_pybullet():
    out = subprocess.run([sys.executable, "-c", SCRIPT], cwd=paths.REPO, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split("\n")[0] == "True True []", out.stdout
