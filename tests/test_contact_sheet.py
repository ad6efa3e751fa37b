"""Contact-sheet captions: wrapped to the tile's width, never cut (the demo's captions at 160 px were)."""

import numpy as np
import OpenImageIO as oiio
import pytest

from renderer.products.multiperspective.contact import caption_lines, contact_sheet, label_image

CAPTION = "checker orthographic 2e-05px"  # the longest demo caption at `docs/cli.md`'s --width 160


@pytest.mark.parametrize("width", [96, 160, 192, 400])
def test_every_caption_line_fits_the_tile(width):
    lines = caption_lines(CAPTION, width - 4)
    assert " ".join(lines) == CAPTION  # nothing dropped
    for line in lines:  # measured with OpenImageIO's own text metrics, the font label_image renders
        assert oiio.ImageBufAlgo.text_size(line, 13).width <= width - 4 or " " not in line
    assert (len(lines) == 1) == (oiio.ImageBufAlgo.text_size(CAPTION, 13).width <= width - 4)


def test_the_rendered_caption_stays_inside_the_strip():
    img = np.zeros((120, 160, 3), np.uint8)
    out = label_image(img, CAPTION)
    strip = out[120:]
    assert strip.shape[0] == 18 * len(caption_lines(CAPTION, 156))  # one 18-pixel line each
    ink = np.nonzero(strip.max(axis=(0, 2)) > 0)[0]
    assert ink.size and ink.max() < 160 - 1  # the text ends before the right edge: not cut off
    # every line has ink (the second line was lost before: one 18-pixel strip of a 176-pixel text)
    for i in range(strip.shape[0] // 18):
        assert strip[18 * i:18 * (i + 1)].max() > 0


def test_tiles_of_one_sheet_line_up(tmp_path):
    imgs = [np.full((30, 160, 3), 0.5, np.float32)] * 2
    sheet = contact_sheet(tmp_path / "s.png", imgs, ["box pinhole 1e-06px", CAPTION], columns=2)
    n = len(caption_lines(CAPTION, 156))
    assert sheet.shape[0] == 4 + 30 + 18 * n + 4  # both tiles get the taller caption strip
