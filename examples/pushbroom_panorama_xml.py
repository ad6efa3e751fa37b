"""A pushbroom panorama of a Mitsuba XML scene of your own (here: one this script writes, in the hundreds of units).

Run: ``.venv/bin/python examples/pushbroom_panorama_xml.py [--out street.png] [--width 512] [--height 96]``.
The panorama's path runs along the scene sensor's right vector, in the scene's units (``lincam panorama``).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from renderer.cli import main as lincam

SCENE = """<scene version="3.0.0">
    <default name="spp" value="16"/>
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="50"/>
        <transform name="to_world"><lookat origin="0, 150, 700" target="0, 150, 0" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="256"/><integer name="height" value="96"/>
            <rfilter type="box"/></film>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
    </sensor>
    <emitter type="constant"><rgb name="radiance" value="0.6, 0.7, 0.9"/></emitter>
    <emitter type="directional"><vector name="direction" value="-0.4, -0.8, -0.4"/>
        <rgb name="irradiance" value="2.5, 2.3, 2.0"/></emitter>
    <shape type="rectangle">  <!-- a 1600-unit facade with a checker texture -->
        <transform name="to_world"><scale x="800" y="200" z="1"/><translate y="200"/></transform>
        <bsdf type="diffuse"><texture type="checkerboard" name="reflectance">
            <rgb name="color0" value="0.75, 0.5, 0.35"/><rgb name="color1" value="0.2, 0.25, 0.4"/>
            <transform name="to_uv"><scale x="40" y="10"/></transform></texture></bsdf>
    </shape>
    <shape type="rectangle">  <!-- the street -->
        <transform name="to_world"><scale x="800" y="400" z="1"/><rotate x="1" angle="-90"/>
            <translate z="400"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.4, 0.4, 0.4"/></bsdf>
    </shape>
</scene>
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="street.png")
    ap.add_argument("--width", type=int, default=512)
    ap.add_argument("--height", type=int, default=96)
    ap.add_argument("--spp", type=int, default=16)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        scene = Path(d) / "street.xml"
        scene.write_text(SCENE)
        # 1200 scene units of street, seen by one pushbroom camera
        rc = lincam(["panorama", "--scene", str(scene), "--length", "1200", "--vfov", "40", "--width", str(args.width),
                     "--height", str(args.height), "--spp", str(args.spp), "--out", args.out])
    raise SystemExit(rc)


if __name__ == "__main__":
    main()
