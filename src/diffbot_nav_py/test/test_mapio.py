"""mapio: map_server's pixel semantics (upstream utest cases), map_saver output, round trips, errors."""
import os

import numpy as np
import pytest
from numpy.testing import assert_array_equal
from PIL import Image

from diffbot_nav_py.grid import GridInfo
from diffbot_nav_py.mapio import MapLoadError, OccupancyMap, load_image_map, load_map, save_map


def write_yaml(path, **fields):
    with open(path, "w") as f:
        for k, v in fields.items():
            f.write(f"{k}: {v}\n")
    return str(path)


@pytest.fixture
def spectrum(tmp_path):
    """16 x 16 greyscale image holding every value 0..255 once (upstream's spectrum.png)."""
    path = tmp_path / "spectrum.png"
    Image.fromarray(np.arange(256, dtype=np.uint8).reshape(16, 16), "L").save(path)
    return str(path)


def test_spectrum_trinary_scale_raw(spectrum):
    m = load_image_map(spectrum, 0.1, occupied_thresh=0.65, free_thresh=0.1, mode="trinary")
    assert (m.data == 100).sum() == 90 and (m.data == 0).sum() == 26 and (m.data == -1).sum() == 140
    m = load_image_map(spectrum, 0.1, occupied_thresh=0.65, free_thresh=0.1, mode="scale")
    mid = (m.data >= 1) & (m.data <= 99)
    assert (m.data == 100).sum() == 90 and (m.data == 0).sum() == 26 and mid.sum() == 140
    m = load_image_map(spectrum, 0.1, occupied_thresh=0.65, free_thresh=0.1, mode="raw")
    assert_array_equal(np.sort(m.data.view(np.uint8).ravel()), np.arange(256))


def test_rows_flipped_and_placement(tmp_path):
    img = np.full((4, 6), 254, dtype=np.uint8)
    img[0, 0] = 0            # top-left pixel: the last grid row, first column
    Image.fromarray(img, "L").save(tmp_path / "m.pgm")
    y = write_yaml(tmp_path / "m.yaml", image="m.pgm", resolution=0.1, origin="[2.0, 3.0, 1.0]",
                   negate=0, occupied_thresh=0.65, free_thresh=0.196)
    m = load_map(y)
    assert m.data.shape == (4, 6)
    assert m.data[3, 0] == 100 and (m.data == 100).sum() == 1 and (m.data == 0).sum() == 23
    assert m.info == GridInfo(0.1, 6, 4, 2.0, 3.0, 1.0)


def test_negate_and_alpha(tmp_path):
    rgba = np.zeros((2, 2, 4), dtype=np.uint8)
    rgba[..., 3] = 255
    rgba[0, 0, :3] = 255          # white
    rgba[0, 1, :3] = 128          # opaque grey
    rgba[1, 1, :3] = 128          # transparent grey
    rgba[1, 1, 3] = 0
    Image.fromarray(rgba, "RGBA").save(tmp_path / "a.png")
    y = write_yaml(tmp_path / "a.yaml", image="a.png", resolution=1.0, origin="[0, 0, 0]",
                   negate=1, occupied_thresh=0.65, free_thresh=0.196, mode="scale")
    m = load_map(y)
    # negated: white is occupied, black free; grey is scaled, or unknown where transparent
    assert m.data[1, 0] == 100      # top-left pixel is grid row 1
    assert m.data[0, 0] == 0        # bottom-left: opaque black
    p = 128 / 255                   # negated grey 128 -> avg 127 -> p = 128/255
    assert m.data[1, 1] == int(1 + 98 * (p - 0.196) / (0.65 - 0.196))
    assert m.data[0, 1] == -1       # bottom-right pixel: transparent grey


def test_load_save_load_identity(tmp_path):
    rng = np.random.default_rng(1)
    data = rng.choice(np.array([-1, 0, 100], dtype=np.int8), size=(37, 53))
    m = OccupancyMap(data, GridInfo(0.05, 53, 37, -1.25, 4.5, 0.3))
    pgm, yml = save_map(m, str(tmp_path / "out" / "saved"))
    with open(pgm, "rb") as f:
        head = f.read(64)
    assert head.startswith(b"P5\n# CREATOR: map_saver.cpp 0.050 m/pix\n53 37\n255\n")
    m2 = load_map(yml)
    assert_array_equal(m2.data, data)
    assert m2.info == m.info
    pgm2, yml2 = save_map(m2, str(tmp_path / "again"))
    assert_array_equal(load_map(yml2).data, data)
    with open(pgm, "rb") as a, open(pgm2, "rb") as b:
        assert a.read() == b.read()


def test_saver_thresholds_and_pixel_values(tmp_path):
    data = np.array([[0, 25, 26, 64, 65, 100, -1]], dtype=np.int8)
    m = OccupancyMap(data, GridInfo(1.0, 7, 1))
    pgm, yml = save_map(m, str(tmp_path / "t"))
    pixels = np.asarray(Image.open(pgm))
    assert_array_equal(pixels[0], [254, 254, 205, 205, 0, 0, 205])
    text = open(yml).read()
    assert "occupied_thresh: 0.65" in text and "free_thresh: 0.196" in text and "image: t.pgm" in text
    pgm, yml = save_map(m, str(tmp_path / "u"), occupied_thresh=0.5, free_thresh=0.1)
    assert_array_equal(np.asarray(Image.open(pgm))[0], [254, 205, 205, 0, 0, 0, 205])
    assert "occupied_thresh: 0.5" in open(yml).read()
    with pytest.raises(ValueError):
        save_map(m, str(tmp_path / "v"), occupied_thresh=0.2, free_thresh=0.3)


@pytest.mark.parametrize("missing", ["image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh"])
def test_missing_field_is_named(tmp_path, missing):
    Image.fromarray(np.zeros((2, 2), np.uint8), "L").save(tmp_path / "m.pgm")
    fields = dict(image="m.pgm", resolution=0.1, origin="[0, 0, 0]", negate=0, occupied_thresh=0.65,
                  free_thresh=0.196)
    del fields[missing]
    with pytest.raises(MapLoadError, match=f"'{missing}'"):
        load_map(write_yaml(tmp_path / "m.yaml", **fields))


def test_bad_files_and_fields(tmp_path):
    with pytest.raises(MapLoadError, match="foo"):
        load_map(str(tmp_path / "foo.yaml"))
    bad = tmp_path / "bad.yaml"
    bad.write_text("image: [unclosed\n")
    with pytest.raises(MapLoadError, match="does not parse"):
        load_map(str(bad))
    y = write_yaml(tmp_path / "n.yaml", image="nothere.pgm", resolution=0.1, origin="[0, 0, 0]", negate=0,
                   occupied_thresh=0.65, free_thresh=0.196)
    with pytest.raises(MapLoadError, match="nothere.pgm"):
        load_map(y)
    (tmp_path / "junk.pgm").write_bytes(b"not an image")
    y = write_yaml(tmp_path / "j.yaml", image="junk.pgm", resolution=0.1, origin="[0, 0, 0]", negate=0,
                   occupied_thresh=0.65, free_thresh=0.196)
    with pytest.raises(MapLoadError, match="junk.pgm"):
        load_map(y)
    for field, value, pattern in (("mode", "fancy", "mode"), ("resolution", "-1", "resolution"),
                                  ("origin", "[0, 0]", "origin"), ("negate", "2", "negate")):
        fields = dict(image="junk.pgm", resolution=0.1, origin="[0, 0, 0]", negate=0,
                      occupied_thresh=0.65, free_thresh=0.196)
        fields[field] = value
        with pytest.raises(MapLoadError, match=pattern):
            load_map(write_yaml(tmp_path / "f.yaml", **fields))


def test_absolute_image_path(tmp_path):
    Image.fromarray(np.full((3, 3), 254, np.uint8), "L").save(tmp_path / "abs.pgm")
    os.makedirs(tmp_path / "elsewhere")
    y = write_yaml(tmp_path / "elsewhere" / "m.yaml", image=str(tmp_path / "abs.pgm"), resolution=0.1,
                   origin="[0, 0, 0]", negate=0, occupied_thresh=0.65, free_thresh=0.196)
    assert (load_map(y).data == 0).all()
