"""Regenerates tests/data/sdk_packets.json: one packet of random bytes per
lidar profile (16 pixels, 16 columns) and what the Ouster SDK's
PacketFormat (ouster-sdk on PyPI) decodes from it: header fields and, on
sampled pixels, every field of both returns. It checks each profile's
layout bit for bit, including the profiles no shared recording carries.

Run from the repository root with ouster-sdk installed:
    python3 tests/data/make_sdk_packets.py
"""
import json

import numpy as np
from ouster.sdk import core

PROFILES = [
    "LEGACY",
    "RNG19_RFL8_SIG16_NIR16",
    "RNG15_RFL8_NIR8",
    "RNG19_RFL8_SIG16_NIR16_DUAL",
    "RNG15_RFL8_NIR8_DUAL",
    "FUSA_RNG15_RFL8_NIR8_DUAL",
    "FIVE_WORD_PIXEL",
    "RNG15_RFL8_NIR8_ZONE16",
    "RNG19_RFL8_SIG16_NIR16_ZONE16",
    "RNG15_RFL8_WIN8",
    "RNG19_RFL8_SIG16_ZONE16_DUAL",
    "RNG19_RFL8_SIG16_NIR16_RGB16",
    "RNG19_RFL8_SIG16_NIR16_RGB16_DUAL",
]
FIELDS = ["RANGE", "REFLECTIVITY", "NEAR_IR", "SIGNAL", "RANGE2", "REFLECTIVITY2", "SIGNAL2"]


def main():
    rs = np.random.RandomState(14)
    out = []
    for name in PROFILES:
        df = core.DataFormat()
        df.udp_profile_lidar = getattr(core.UDPProfileLidar, name)
        df.pixels_per_column = 16
        df.columns_per_packet = 16
        df.columns_per_frame = 1024
        df.pixel_shift_by_row = [0] * 16
        df.column_window = (0, 1023)
        if name.startswith("FUSA_"):
            df.header_type = core.HeaderType.FUSA
        pf = core.PacketFormat(df)
        buf = rs.randint(0, 256, size=pf.lidar_packet_size).astype(np.uint8)
        fields = {f: pf.packet_field(f, buf) for f in FIELDS if f in pf.fields}
        mid = pf.packet_header(core.ColHeader.MEASUREMENT_ID, buf)
        status = pf.packet_header(core.ColHeader.STATUS, buf)
        pixels = []
        for k in range(48):
            p, c = int(rs.randint(16)), int(rs.randint(16))
            px = {"pixel": p, "column": c}
            for f, img in fields.items():
                px[f.lower()] = int(img[p, c])
            pixels.append(px)
        case = {
            "profile": name,
            "bytes_hex": bytes(buf).hex(),
            "frame_id": int(pf.frame_id(buf)),
            "measurement_id": [int(v) for v in mid],
            "status": [int(v) for v in status],
            "pixels": pixels,
        }
        if name != "LEGACY":
            case["init_id"] = int(pf.init_id(buf))
            case["serial_number"] = int(pf.prod_sn(buf))
            crc = pf.crc(buf)
            case["crc_carried"] = None if crc is None else int(crc)
            case["crc_computed"] = int(pf.calculate_crc(buf))
        out.append(case)
    json.dump({"generator": "ouster-sdk " + __import__("ouster.sdk").sdk.__version__, "cases": out},
              open("tests/data/sdk_packets.json", "w"), indent=None, separators=(",", ":"))


if __name__ == "__main__":
    main()
