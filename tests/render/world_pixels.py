"""Where a picture draws the world, from its pixels alone (standard library only), for the tests of
the front ends that only hand back PNG bytes (twomr-sim --png, the Python module).

The world-to-pixel map is found from the picture: the longest runs of the wall colour are the
arena's sides (or, without an arena, the longest walls), so their rows and columns give the map;
every other element is then checked where that map puts it, as tests/render/render_test_util.hpp's
MissingWorld does with the renderer's own layout. Colours: render/include/twomr/render/renderer.hpp
(style::wall, style::obstacle)."""

import math
import struct
import zlib

WALL = (96, 96, 96)
OBSTACLE = (214, 214, 214)


class Image:
    """An 8-bit RGB PNG decoded: rows top-down."""

    def __init__(self, png):
        assert png[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
        pos, idat = 8, b""
        while pos < len(png):
            length, kind = struct.unpack(">I4s", png[pos:pos + 8])
            body = png[pos + 8:pos + 8 + length]
            if kind == b"IHDR":
                self.width, self.height, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", body)
                assert (depth, colour, interlace) == (8, 2, 0), "8-bit RGB, not interlaced"
            elif kind == b"IDAT":
                idat += body
            pos += 12 + length
        raw, stride = zlib.decompress(idat), 3 * self.width
        rows, previous = [], bytearray(stride)
        for y in range(self.height):
            kind, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
            for i in range(stride):
                a = line[i - 3] if i >= 3 else 0
                b, c = previous[i], previous[i - 3] if i >= 3 else 0
                if kind == 1:
                    line[i] = (line[i] + a) & 255
                elif kind == 2:
                    line[i] = (line[i] + b) & 255
                elif kind == 3:
                    line[i] = (line[i] + (a + b) // 2) & 255
                elif kind == 4:
                    p = a + b - c
                    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                    line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
            rows.append(bytes(line))
            previous = line
        self.rows = rows

    def pixel(self, x, y):
        row = self.rows[y]
        return row[3 * x], row[3 * x + 1], row[3 * x + 2]

    def near(self, x, y, colour, tolerance, reach=0):
        """Whether a pixel within `reach` of (x, y) is within `tolerance` of the colour."""
        for dy in range(-reach, reach + 1):
            for dx in range(-reach, reach + 1):
                px, py = int(x) + dx, int(y) + dy
                if 0 <= px < self.width and 0 <= py < self.height:
                    if max(abs(a - b) for a, b in zip(self.pixel(px, py), colour)) <= tolerance:
                        return True
        return False


def _wall_mask(image):
    """Per row, whether each pixel is within 2 of the wall colour (the frame's grey is 6 off)."""
    mask = []
    for row in image.rows:
        mask.append([abs(row[i] - WALL[0]) <= 2 and abs(row[i + 1] - WALL[1]) <= 2 and abs(row[i + 2] - WALL[2]) <= 2
                     for i in range(0, len(row), 3)])
    return mask


def _runs(mask, horizontal):
    """Per row (or column): (wall-coloured pixels in it, where its longest run starts, that run's
    length)."""
    lines = mask if horizontal else [list(column) for column in zip(*mask)]
    result = []
    for line in lines:
        best, best_start, run, start = 0, 0, 0, 0
        for j, wall in enumerate(line):
            if wall:
                if run == 0:
                    start = j
                run += 1
                if run > best:
                    best, best_start = run, start
            else:
                run = 0
        result.append((sum(line), best_start, best))
    return result


def _lines(runs, fraction=0.7):
    """The lines with nearly the most wall pixels (the arena's sides, with paths and footprints
    over parts of them): (centre index, longest run's start, its length) each, adjacent indices
    (a line a few pixels thick) merged."""
    most = max(count for count, _, _ in runs)
    lines, group = [], []
    for i, (count, start, length) in enumerate(runs):
        if most > 0 and count >= fraction * most:
            if group and i != group[-1][0] + 1:
                lines.append(group)
                group = []
            group.append((i, start, length))
        elif group:
            lines.append(group)
            group = []
    if group:
        lines.append(group)
    return [(sum(i for i, _, _ in g) / len(g), min(s for _, s, _ in g), max(n for _, _, n in g)) for g in lines]


class WorldToPixel:
    """x_px = x0_px + scale (x - x0), y_px = y0_px - scale (y - y0) (image y grows downwards)."""

    def __init__(self, x_m, x_px, y_m, y_px, scale_x, scale_y):
        self.x_m, self.x_px, self.y_m, self.y_px = x_m, x_px, y_m, y_px
        self.scale_x, self.scale_y = scale_x, scale_y

    def __call__(self, x, y):
        return self.x_px + self.scale_x * (x - self.x_m) + 0.5, self.y_px - self.scale_y * (y - self.y_m) + 0.5


def map_from_arena(image, arena):
    """The map from the arena's four sides, the picture's longest wall-coloured lines."""
    mask = _wall_mask(image)
    rows = _lines(_runs(mask, True))
    cols = _lines(_runs(mask, False))
    assert len(rows) == 2 and len(cols) == 2, f"arena sides: rows {rows}, columns {cols}"
    (top, _, _), (bottom, _, _) = rows
    (left, _, _), (right, _, _) = cols
    # The view is fitted to the arena: its box fills much of the picture.
    assert right - left >= 0.25 * image.width and bottom - top >= 0.25 * image.height, (rows, cols)
    x0, y0, x1, y1 = arena
    return WorldToPixel(x0, left, y0, bottom, (right - left) / (x1 - x0), (bottom - top) / (y1 - y0))


def map_from_walls(image, walls):
    """The map from two parallel horizontal walls of equal length, the picture's longest lines,
    with nothing drawn over them (their longest runs are the walls)."""
    rows = _lines(_runs(_wall_mask(image), True))
    assert len(rows) == 2, f"two walls: rows {rows}"
    (top, start, length), (bottom, _, other_length) = rows
    # The walls are equal and the view is fitted to them: long lines of one length.
    assert length >= 0.25 * image.width and abs(length - other_length) <= 2, rows
    upper, lower = sorted(walls, key=lambda w: -w["from"][1])
    x_from, x_to = sorted([upper["from"][0], upper["to"][0]])
    scale_x = length / (x_to - x_from)
    return WorldToPixel(x_from, start, lower["from"][1], bottom, scale_x,
                        (bottom - top) / (upper["from"][1] - lower["from"][1]))


def missing_world(image, to_pixel, world, min_fraction=0.9):
    """The names of the elements of `world` (a scenario's "world" JSON) the picture does not show
    where to_pixel puts them: the wall colour (at least half) along 90 % of each outline (within a pixel), the
    obstacle fill inside each obstacle."""
    missing = []
    scale = min(to_pixel.scale_x, to_pixel.scale_y)

    def wall_at(x, y):
        # 60: at least half covered by the wall colour (a thin anti-aliased outline), as MissingWorld.
        return image.near(*to_pixel(x, y), WALL, 60, reach=1)

    def fill_at(x, y):
        return image.near(*to_pixel(x, y), OBSTACLE, 3)

    def segment_shown(a, b):
        points = max(2, int(math.hypot(b[0] - a[0], b[1] - a[1]) * scale / 2))
        shown = sum(wall_at(a[0] + (k + 0.5) / points * (b[0] - a[0]), a[1] + (k + 0.5) / points * (b[1] - a[1]))
                    for k in range(points))
        return shown >= min_fraction * points

    if "arena" in world:
        x0, y0, x1, y1 = world["arena"]
        for side, a, b in (("left", (x0, y0), (x0, y1)), ("right", (x1, y0), (x1, y1)),
                           ("bottom", (x0, y0), (x1, y0)), ("top", (x0, y1), (x1, y1))):
            if not segment_shown(a, b):
                missing.append(f"arena ({side})")
    for wall in world.get("walls", []):
        if not segment_shown(wall["from"], wall["to"]):
            missing.append(wall["name"])
    for obstacle in world.get("obstacles", []):
        if "disc" in obstacle:
            (cx, cy), r = obstacle["disc"]["center"], obstacle["disc"]["radius"]
            angles = [2 * math.pi * k / 64 for k in range(64)]
            rim = sum(wall_at(cx + r * math.cos(a), cy + r * math.sin(a)) for a in angles)
            inside = sum(fill_at(cx + 0.5 * r * math.cos(a), cy + 0.5 * r * math.sin(a)) for a in angles)
            shown = rim >= min_fraction * 64 and inside >= min_fraction * 64
        else:
            corners = obstacle["polygon"]
            cx = sum(c[0] for c in corners) / len(corners)
            cy = sum(c[1] for c in corners) / len(corners)
            edges = all(segment_shown(corners[k], corners[(k + 1) % len(corners)]) for k in range(len(corners)))
            inside = sum(fill_at(0.5 * (cx + c[0]), 0.5 * (cy + c[1])) for c in corners)
            shown = edges and inside >= min_fraction * len(corners)
        if not shown:
            missing.append(obstacle["name"])
    return missing


def check_world_picture(png, world):
    """Asserts that the picture shows the whole world where it is, in one scale on both axes, and
    returns the map it found. With an arena, its sides give the map; without one, the two longest
    (horizontal, parallel) walls do."""
    image = Image(png)
    to_pixel = map_from_arena(image, world["arena"]) if "arena" in world else map_from_walls(image, world["walls"])
    # One scale on both axes (docs/rendering.md), within the lines' thickness.
    assert abs(to_pixel.scale_x - to_pixel.scale_y) <= 0.02 * to_pixel.scale_x, (to_pixel.scale_x, to_pixel.scale_y)
    assert missing_world(image, to_pixel, world) == []
    return image, to_pixel
