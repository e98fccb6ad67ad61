#!/usr/bin/env python3
"""Writes scenes/sky-sunset.hdr: a 128 x 64 equirectangular sky for Prism's [environment].

A low sun (radiance 1500 W/(m^2 sr), 2.5 degrees across) 20 degrees above the horizon
toward -Z+X, a blue gradient from the horizon to the zenith, a warm glow around the sun, and
a dim ground below the horizon. The mapping is Prism's (crates/prism-cpu/src/environment.rs):
row 0 is the zenith, u = 0.5 looks down -Z, u grows toward +X. Written as flat (uncompressed)
Radiance RGBE scanlines: 128 * 64 * 4 bytes + header, about 32 KiB. Each texel is the mean radiance over
its area (8 x 8 subsamples), so the sun keeps its power: about 2.2 W/m^2 of irradiance on a
surface facing it.

    python3 scenes/make-sky.py        # from the repository root
"""
import math
import os

W, H = 128, 64
SUN_ELEVATION = math.radians(20.0)
SUN_AZIMUTH = math.radians(35.0)  # from -Z toward +X
SUN_RADIUS = math.radians(1.25)
SUN = (1500.0, 1300.0, 1000.0)


def direction(u, v):
    """Prism's uv_to_direction."""
    phi = (u - 0.5) * 2.0 * math.pi
    theta = v * math.pi
    return (math.sin(theta) * math.sin(phi), math.cos(theta), -math.sin(theta) * math.cos(phi))


def radiance(d):
    sun = (
        math.cos(SUN_ELEVATION) * math.sin(SUN_AZIMUTH),
        math.sin(SUN_ELEVATION),
        -math.cos(SUN_ELEVATION) * math.cos(SUN_AZIMUTH),
    )
    cos_sun = sum(a * b for a, b in zip(d, sun))
    angle = math.acos(max(-1.0, min(1.0, cos_sun)))
    if angle < SUN_RADIUS:
        return SUN
    y = d[1]
    if y < 0.0:
        # Ground: a dim warm grey, darker straight down.
        g = 0.08 + 0.07 * (1.0 + y)
        return (g * 1.1, g, g * 0.85)
    t = y ** 0.5
    horizon, zenith = (1.1, 0.9, 0.75), (0.25, 0.45, 0.95)
    sky = [h + (z - h) * t for h, z in zip(horizon, zenith)]
    glow = 1.5 * math.exp(-angle / math.radians(12.0))
    return (sky[0] + glow * 1.0, sky[1] + glow * 0.6, sky[2] + glow * 0.3)


def rgbe(c):
    v = max(c)
    if v < 1e-32:
        return b"\0\0\0\0"
    m, e = math.frexp(v)
    scale = m * 256.0 / v
    return bytes([min(255, int(x * scale)) for x in c] + [e + 128])


def main():
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "sky-sunset.hdr")
    rows = []
    for y in range(H):
        row = bytearray()
        for x in range(W):
            # The mean of 8 x 8 subsamples, so that the sun (smaller than a texel) keeps
            # its power whatever texel it falls in.
            n = 8
            acc = [0.0, 0.0, 0.0]
            for j in range(n):
                for i in range(n):
                    c = radiance(direction((x + (i + 0.5) / n) / W, (y + (j + 0.5) / n) / H))
                    acc = [a + b / (n * n) for a, b in zip(acc, c)]
            row += rgbe(acc)
        rows.append(bytes(row))
    with open(out, "wb") as f:
        f.write(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n")
        f.write(f"-Y {H} +X {W}\n".encode())
        for r in rows:
            f.write(r)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
