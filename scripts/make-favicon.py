"""Draw app/api/static/favicon.ico: a green disc with a white route between two dots.

Run once (``python scripts/make-favicon.py``); the .ico is committed. Pillow comes with
matplotlib (a dev dependency).
"""

from pathlib import Path

from PIL import Image, ImageDraw

OUT = Path(__file__).resolve().parents[1] / "app" / "api" / "static" / "favicon.ico"
S = 256  # drawn large, downsampled into the icon's sizes
img = Image.new("RGBA", (S, S), (0, 0, 0, 0))
d = ImageDraw.Draw(img)
d.ellipse((8, 8, S - 8, S - 8), fill=(26, 152, 80, 255))
route = [(70, 190), (105, 130), (150, 150), (186, 70)]
d.line(route, fill=(255, 255, 255, 255), width=22, joint="curve")
for x, y in (route[0], route[-1]):
    d.ellipse((x - 22, y - 22, x + 22, y + 22), fill=(255, 255, 255, 255))
img.save(OUT, sizes=[(16, 16), (32, 32), (48, 48)])
print(OUT, OUT.stat().st_size, "bytes")
