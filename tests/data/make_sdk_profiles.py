"""Regenerates tests/data/sdk_profiles.json: for each recording of the lidar
profiles beyond LEGACY (low bandwidth RNG15, dual return, fw 3.x CRC, an
azimuth window, the FUSA dual-return header), what the Ouster SDK
(ouster-sdk on PyPI) reads: frames and their columns, and per sampled
pixel the range, reflectivity, near-infrared and signal of each return
with its XYZ.

Run from the repository root with ouster-sdk installed:
    python3 tests/data/make_sdk_profiles.py tests/data/ouster
The recordings are read from the given folder and are not copied here; only
the sampled expected values are kept.
"""
import json
import sys

import numpy as np
from ouster.sdk import core, pcap

CASES = [
    ("OS-0-128-U1_v2.3.0_1024x10.pcap", "OS-0-128-U1_v2.3.0_1024x10.json"),
    ("OS-0-32-U1_v2.2.0_1024x10.pcap", "OS-0-32-U1_v2.2.0_1024x10.json"),
    ("crc_test.pcap", "crc_test.json"),
    ("windowed_frame1.pcap", "windowed_frame1_0.json"),
    ("same_ports.pcap", "same_ports.1.json"),
    ("same_ports.pcap", "same_ports.2.json"),
]

F = core.ChanField


def field(scan, name):
    if name in scan.fields:
        return scan.field(name)
    return None


def main(folder):
    out = []
    for pcap_name, meta_name in CASES:
        source = pcap.PcapScanSource(  # the SDK 1.0 reader of one sensor's scans
            f"{folder}/{pcap_name}", meta=[f"{folder}/{meta_name}"])
        info = source.sensor_info[0]
        scans = [s[0] for s in source if s[0] is not None]
        scan = scans[0]
        lut = core.XYZLut(info)
        rng = scan.field(F.RANGE)  # staggered, mm
        rng2 = field(scan, F.RANGE2)
        xyz = lut(rng)
        xyz2 = lut(rng2) if rng2 is not None else None
        fields = {
            "reflectivity": field(scan, F.REFLECTIVITY),
            "near_ir": field(scan, F.NEAR_IR),
            "signal": field(scan, F.SIGNAL),
            "range2_mm": rng2,
            "reflectivity2": field(scan, F.REFLECTIVITY2),
        }
        rs = np.random.RandomState(7)
        h, w = rng.shape
        candidates = [(b, c) for b in range(h) for c in range(w)
                      if rng[b, c] != 0 or (rng2 is not None and rng2[b, c] != 0)]
        picks = rs.permutation(len(candidates))[:120]
        samples = []
        for k in sorted(picks):
            b, c = candidates[k]
            s = {"beam": int(b), "column": int(c), "range_mm": int(rng[b, c]),
                 "xyz_m": [float(v) for v in xyz[b, c]]}
            for name, img in fields.items():
                if img is not None:
                    s[name] = int(img[b, c])
            if xyz2 is not None:
                s["xyz2_m"] = [float(v) for v in xyz2[b, c]]
            samples.append(s)
        status = scan.status
        out.append({
            "pcap": pcap_name, "metadata": meta_name,
            "profile": str(info.format.udp_profile_lidar),
            "frames": len(scans),
            "frame_ids": [int(s.frame_id) for s in scans],
            "columns_received": [int(np.count_nonzero(s.status & 1)) for s in scans],
            "complete": [bool(s.complete(info.format.column_window)) for s in scans],
            "column_window": [int(v) for v in info.format.column_window],
            "lidar_to_sensor_transform": [float(v) for v in np.asarray(info.lidar_to_sensor_transform).reshape(-1)],
            "sensor_to_body": [float(v) for v in np.asarray(info.sensor_to_body).reshape(-1)],
            "samples": samples,
        })
    json.dump({"generator": "ouster-sdk " + __import__("ouster.sdk").sdk.__version__, "cases": out},
              open("tests/data/sdk_profiles.json", "w"), indent=None, separators=(",", ":"))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "tests/data/ouster")
