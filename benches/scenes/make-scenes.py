#!/usr/bin/env python3
"""Writes the filter-accuracy test scenes next to this script.

    python3 benches/scenes/make-scenes.py

Every scene is a 2048x1024 canvas with an opaque background and clamped wrap
modes, built only from filled and stroked paths, circles, rects and text.
"""

import math
import struct
from pathlib import Path

W, H = 2048, 1024
OUT = Path(__file__).resolve().parent


def num(v):
    """Shortest decimal of v to 3 places."""
    s = f"{v:.3f}".rstrip("0").rstrip(".")
    return "0" if s == "-0" else s


def svg(background, body):
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {W} {H}" '
        f'width="{W}" height="{H}" data-vtex-wrap="clamp clamp">\n'
        f'<rect x="0" y="0" width="{W}" height="{H}" fill="{background}"/>\n'
        + "".join(line + "\n" for line in body)
        + "</svg>\n"
    )


def zone_plate(n_rings=400, radius=1000.0, cx=1024, cy=512):
    """Binary zone plate: ring n ends at radius * sqrt(n / n_rings)."""
    body = []
    for n in range(n_rings, 0, -1):
        r = radius * math.sqrt(n / n_rings)
        fill = "#000" if n % 2 == 0 else "#fff"
        body.append(f'<circle cx="{cx}" cy="{cy}" r="{num(r)}" fill="{fill}"/>')
    return svg("#777", body)


def clip_line(px, py, dx, dy, x0, y0, x1, y1):
    """The part of the line p + t*d inside the box, or None (Liang-Barsky)."""
    lo, hi = -math.inf, math.inf
    for p, d, a, b in ((px, dx, x0, x1), (py, dy, y0, y1)):
        if abs(d) < 1e-12:
            if not a <= p <= b:
                return None
            continue
        ta, tb = (a - p) / d, (b - p) / d
        lo, hi = max(lo, min(ta, tb)), min(hi, max(ta, tb))
    if hi - lo < 1e-9:
        return None
    return (px + lo * dx, py + lo * dy, px + hi * dx, py + hi * dy)


def hatch(x0, y0, x1, y1, angle_deg, spacing):
    """Path data of parallel lines at angle_deg (anticlockwise from +x) filling a box.

    Corner pieces shorter than 8 units are left out.
    """
    a = math.radians(angle_deg)
    dx, dy = math.cos(a), -math.sin(a)
    nx, ny = -dy, dx
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    reach = math.hypot(x1 - x0, y1 - y0) / 2
    k_max = int(reach / spacing) + 1
    parts = []
    for k in range(-k_max, k_max + 1):
        seg = clip_line(cx + nx * k * spacing, cy + ny * k * spacing, dx, dy, x0, y0, x1, y1)
        if seg and math.hypot(seg[2] - seg[0], seg[3] - seg[1]) >= 8:
            ax, ay, bx, by = seg
            parts.append(f"M{num(ax)} {num(ay)}L{num(bx)} {num(by)}")
    return "".join(parts)


def thin_lines():
    angles = [0, 3, 30, 45, 80, 90]
    widths = [2, 1, 0.5, 0.25, 0.125]
    body = ['<g fill="none" stroke="#000">']
    # Left 1536 units: one block per (angle, width), angles across, widths down.
    bw, bh, margin, spacing = 256, H / len(widths), 10, 6
    for row, width in enumerate(widths):
        for col, angle in enumerate(angles):
            x0, y0 = col * bw + margin, row * bh + margin
            x1, y1 = (col + 1) * bw - margin, (row + 1) * bh - margin
            d = hatch(x0, y0, x1, y1, angle, spacing)
            body.append(f'<path stroke-width="{num(width)}" d="{d}"/>')
    # Top right: concentric circles.
    body.append('<g stroke-width="0.5">')
    for r in range(4, 245, 4):
        body.append(f'<circle cx="1792" cy="256" r="{r}"/>')
    body.append("</g>")
    # Bottom right: a fan of 91 lines, 1 degree apart, from a corner.
    ox, oy, length = 1546, 1014, 480
    d = "".join(
        f"M{ox} {oy}L{num(ox + length * math.cos(math.radians(a)))} "
        f"{num(oy - length * math.sin(math.radians(a)))}"
        for a in range(0, 91)
    )
    body.append(f'<path stroke-width="1" d="{d}"/>')
    body.append("</g>")
    return svg("#fff", body)


TEXT_LINES = [
    "The quick brown fox jumps over the lazy dog.",
    "0123456789 +-=/ 3.14159 2.71828 1.41421 (42) [256] {1024}",
    "SPHINX OF BLACK QUARTZ, JUDGE MY VOW!",
    "Pack my box with five dozen liquor jugs; 0987654321.",
]
FONT = Path("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf")
# Mean advance of DejaVu Sans in em, used when the font file is missing.
FALLBACK_ADVANCE = 0.62


def font_advances(path):
    """Advance widths in em by code point, from a TrueType cmap (format 4) and hmtx."""
    data = path.read_bytes()
    num_tables = struct.unpack_from(">H", data, 4)[0]
    tables = {}
    for i in range(num_tables):
        tag, _, offset, _ = struct.unpack_from(">4sIII", data, 12 + 16 * i)
        tables[tag.decode()] = offset
    units_per_em = struct.unpack_from(">H", data, tables["head"] + 18)[0]
    num_metrics = struct.unpack_from(">H", data, tables["hhea"] + 34)[0]

    def advance(glyph):
        glyph = min(glyph, num_metrics - 1)
        return struct.unpack_from(">H", data, tables["hmtx"] + 4 * glyph)[0] / units_per_em

    cmap = tables["cmap"]
    for i in range(struct.unpack_from(">H", data, cmap + 2)[0]):
        platform, encoding, offset = struct.unpack_from(">HHI", data, cmap + 4 + 8 * i)
        sub = cmap + offset
        if (platform, encoding) == (3, 1) and struct.unpack_from(">H", data, sub)[0] == 4:
            break
    else:
        raise ValueError("no Unicode BMP cmap")
    segs = struct.unpack_from(">H", data, sub + 6)[0] // 2
    ends, starts = sub + 14, sub + 16 + 2 * segs
    deltas, range_offsets = starts + 2 * segs, starts + 4 * segs
    widths = {}
    for code in range(32, 127):
        for s in range(segs):
            if struct.unpack_from(">H", data, ends + 2 * s)[0] >= code:
                break
        start, delta, ro = (
            struct.unpack_from(">H", data, table + 2 * s)[0]
            for table in (starts, deltas, range_offsets)
        )
        if code < start:
            continue
        if ro == 0:
            glyph = (code + delta) & 0xFFFF
        else:
            at = range_offsets + 2 * s + ro + 2 * (code - start)
            glyph = struct.unpack_from(">H", data, at)[0]
            glyph = (glyph + delta) & 0xFFFF if glyph else 0
        widths[chr(code)] = advance(glyph)
    return widths


def text_width_em(text, widths):
    if widths is None:
        return len(text) * FALLBACK_ADVANCE
    return sum(widths.get(c, FALLBACK_ADVANCE) for c in text)


def fill_line(base, size, usable, widths):
    """base repeated and cut at a word so that it is at most usable units wide."""
    words = ("   ".join([base] * 64)).split(" ")
    text = ""
    for w in words:
        longer = f"{text} {w}" if text else w
        if text_width_em(longer, widths) * size > usable:
            break
        text = longer
    return text.rstrip()


def esc(text):
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def small_text():
    sizes = [4, 6, 8, 12, 16, 24]
    lines_per_size = 10
    left = 16
    # 1% slack for kerning and rounding.
    usable = (W - 2 * left) * 0.99
    widths = font_advances(FONT) if FONT.exists() else None
    # Spread the groups over the canvas height, the coloured line last.
    text_height = 1.25 * (lines_per_size * sum(sizes) + 10)
    gap = (H - 2 * 12 - text_height) / len(sizes)
    body = ['<g font-family="DejaVu Sans" fill="#222">']
    y = 12.0
    for size in sizes:
        for i in range(lines_per_size):
            text = fill_line(TEXT_LINES[i % len(TEXT_LINES)], size, usable, widths)
            y += size * 1.25
            body.append(f'<text x="{left}" y="{num(y)}" font-size="{size}">{esc(text)}</text>')
        y += gap
    # A line of coloured words at 10 units.
    y += 10 * 1.25
    red, blue = "#d00000", "#0030d0"
    words = [
        ("Coloured", None), ("words:", None), ("red", red), ("and", None), ("blue", blue),
        ("beside", None), ("grey;", None), ("RED", red), ("BLUE", blue), ("crimson", red),
        ("navy", blue), ("0123456789", None), ("redredred", red), ("blueblueblue", blue),
    ]
    spans = " ".join(f'<tspan fill="{c}">{w}</tspan>' if c else w for w, c in words)
    body.append(f'<text x="{left}" y="{num(y)}" font-size="10">{spans}</text>')
    body.append("</g>")
    return svg("#fff", body)


def main():
    for name, make in [
        ("zone-plate.svg", zone_plate),
        ("thin-lines.svg", thin_lines),
        ("small-text.svg", small_text),
    ]:
        path = OUT / name
        path.write_text(make(), encoding="utf-8")
        print(f"{path.name}: {path.stat().st_size} bytes")


if __name__ == "__main__":
    main()
