"""Copy the README's screenshots from the last `make test-browser` run into docs/img/.

    .venv/bin/python tests/browser/readme_images.py

Each is reduced to a 256-colour PNG (screenshots of flat UI compress well), < 300 KB.
"""
from pathlib import Path

from PIL import Image

ROOT = Path(__file__).resolve().parents[2]
CHOSEN = {  # outputs/browser/<shot> -> docs/img/<name>
    "02_inverse_warping_slider_after.png": "browser_warp_explorer.png",
    "11_pseudo_rgbd_slam_rerun.png": "browser_rerun_viewer.png",
}
LIMIT = 300_000

if __name__ == "__main__":
    out = ROOT / "docs" / "img"
    out.mkdir(parents=True, exist_ok=True)
    for shot, name in CHOSEN.items():
        src = ROOT / "outputs" / "browser" / shot
        if not src.is_file():
            raise SystemExit(f"{src} not found: run `make test-browser` first")
        img = Image.open(src).convert("RGB")
        scale = 1.0
        while True:
            im = img if scale == 1.0 else img.resize((round(img.width * scale), round(img.height * scale)), Image.LANCZOS)
            im.quantize(colors=256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE).save(
                out / name, optimize=True)
            if (out / name).stat().st_size < LIMIT or scale < 0.5:
                break
            scale *= 0.85
        print(f"{src.relative_to(ROOT)} -> {(out / name).relative_to(ROOT)} "
              f"({im.width}x{im.height}, {(out / name).stat().st_size / 1e3:.0f} KB)")
