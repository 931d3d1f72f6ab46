"""Regenerates tests/data/sdk_xyz.json: XYZ of sampled pixels of each real
recording, as the Ouster SDK (ouster-sdk on PyPI) computes them.

Run from the repository root with ouster-sdk installed:
    python3 tests/data/make_sdk_xyz.py tests/data/ouster
The recordings are read from the given folder and are not copied here; only
the sampled expected values are kept.
"""
import json
import sys

import numpy as np
from ouster.sdk import core, pcap

CASES = [
    ("OS-1-64_1024x10_fw20.pcap", "OS-1-64_sensor_config_reduced.json"),
    ("OS-1-32-G_v2.1.1_1024x10.pcap", "OS-1-32-G_v2.1.1_1024x10.json"),
    ("OS-2-32-U0_v2.0.0_1024x10.pcap", "OS-2-32-U0_v2.0.0_1024x10.json"),
]

def main(folder):
    out = []
    for pcap_name, meta_name in CASES:
        source = pcap.PcapScanSource(f"{folder}/{pcap_name}", meta=[f"{folder}/{meta_name}"])
        info = source.sensor_info[0]
        scan = next(iter(source))[0]
        rng = scan.field(core.ChanField.RANGE)  # staggered, mm
        xyz = core.XYZLut(info)(scan)  # metres, sensor frame
        rs = np.random.RandomState(7)
        h, w = rng.shape
        samples = []
        while len(samples) < 200:
            b, c = int(rs.randint(h)), int(rs.randint(w))
            if rng[b, c] == 0:
                continue
            samples.append({"beam": b, "column": c, "range_mm": int(rng[b, c]),
                            "xyz_m": [float(v) for v in xyz[b, c]]})
        out.append({"pcap": pcap_name, "metadata": meta_name,
                    "lidar_to_sensor_transform": [float(v) for v in np.asarray(info.lidar_to_sensor_transform).reshape(-1)],
                    "samples": samples})
    json.dump({"generator": "ouster-sdk " + __import__("ouster.sdk").sdk.__version__, "cases": out},
              open("tests/data/sdk_xyz.json", "w"), indent=0)

if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "tests/data/ouster")
