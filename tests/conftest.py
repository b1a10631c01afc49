import json
import os
import tempfile
from pathlib import Path

import numpy as np
import pytest

import rcube

ROOT = Path(__file__).resolve().parents[1]

# The Z-width maps the tests measure go to a cache of their own (the commands they run inherit it),
# never the user's ~/.cache/rcube.
os.environ["RCUBE_CACHE_DIR"] = tempfile.mkdtemp(prefix="rcube-test-cache-")


@pytest.fixture(scope="session")
def dev():
    return rcube.Device.prototype()


@pytest.fixture(scope="session")
def vectors():
    return json.loads((ROOT / "crates/model/tests/model/vectors.json").read_text())


def random_states(dev, n, seed=0):
    """θ uniform within the joint limits, |θ̇| ≤ 10 rad/s, |θ̈| ≤ 1000 rad/s², |F| ≤ 1 N."""
    rng = np.random.default_rng(seed)
    th = rng.uniform(-1, 1, (n, 3)) * dev.theta_max
    dth = rng.uniform(-10, 10, (n, 3))
    ddth = rng.uniform(-1000, 1000, (n, 3))
    f = rng.uniform(-1, 1, (n, 3))
    return th, dth, ddth, f


ASYMMETRIC_TOML = """
format_version = 1
name = "asymmetric test device"

[base]
beta_deg = 30.0
gamma_deg = 20.0
alpha_deg = 10.0

[platform]
mass_g = 180.0

[leg]
s_mm = 233.0
workspace_mm = 110.0
l1_mm = 65.0
l2_mm = 76.0
l3_mm = 65.0
l4_mm = 93.15
l5_mm = 155.0
m1_g = 49.64
m2_g = 56.0
m3_g = 100.8
m4_g = 44.1
m5_g = 61.3
i1_kg_mm2 = 28.5
i3_kg_mm2 = 37.3
i4_kg_mm2 = 45.3
i5_kg_mm2 = 165.96
rotor_kg_mm2 = 164.65
lm1_mm = 14.87
lm3_mm = 7.4
lm4_mm = [43.13, 7.71]
lm5_mm = [74.81, -11.36]
coupler_joint_mm = [40.0, 130.0]
platform_joint_mm = [-45.0, -58.0]

[leg2]
s_mm = 240.0
m4_g = 60.0
l4_mm = 100.0
lm5_mm = [70.0, -5.0]
coupler_joint_mm = [35.0, 128.0]

[leg3]
l1_mm = 70.0
l3_mm = 70.0
m2_g = 70.0
rotor_kg_mm2 = 120.0

[wrist]
axes = ["z", "y", "x"]
gain_deg_per_unit = [68.0, 68.0, 68.0]
offset = [2.5, 2.5, 2.5]
"""


@pytest.fixture(scope="session")
def asym():
    return rcube.Device.from_toml_str(ASYMMETRIC_TOML, "asymmetric.toml")


@pytest.fixture(scope="session")
def asym_file():
    """devices/asymmetric.toml: every leg differs, tilted base."""
    return rcube.Device.from_toml(ROOT / "devices/asymmetric.toml")
