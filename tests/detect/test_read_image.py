"""dltlab.detect.image.read_image: a rendered PNG as float32 grey in 0..1."""

import cv2
import numpy as np
import pytest

from dltlab.detect import read_image
from dltlab.errors import InputError


def test_a_16_bit_png_reads_back_as_float32_in_0_1(tmp_path):
    rng = np.random.default_rng(81)
    raw = rng.integers(0, 65536, (37, 53), dtype=np.uint16)
    raw[0, 0], raw[0, 1] = 0, 65535                 # both ends of the range
    path = tmp_path / "grey16.png"
    assert cv2.imwrite(str(path), raw)
    img = read_image(path)
    assert img.dtype == np.float32 and img.shape == raw.shape
    assert img.min() == 0.0 and img.max() == 1.0
    # float32 of k / 65535: exact to float32 rounding (6e-8 relative)
    np.testing.assert_allclose(img, raw / 65535.0, rtol=0, atol=1e-7)


def test_a_16_bit_colour_png_reads_as_its_grey(tmp_path):
    rng = np.random.default_rng(82)
    bgr = rng.integers(0, 65536, (20, 30, 3), dtype=np.uint16)
    path = tmp_path / "colour16.png"
    assert cv2.imwrite(str(path), bgr)
    img = read_image(str(path))                     # a str path as well as a Path
    assert img.dtype == np.float32 and img.shape == (20, 30)
    # OpenCV's grey (0.299 R + 0.587 G + 0.114 B, rounded to an integer) / 65535
    grey = bgr[..., 2] * 0.299 + bgr[..., 1] * 0.587 + bgr[..., 0] * 0.114
    np.testing.assert_allclose(img, grey / 65535.0, rtol=0, atol=1.5 / 65535)


def test_an_8_bit_png_is_scaled_by_255(tmp_path):
    raw = np.arange(256, dtype=np.uint8).reshape(16, 16)
    path = tmp_path / "grey8.png"
    assert cv2.imwrite(str(path), raw)
    np.testing.assert_allclose(read_image(path), raw / 255.0, rtol=0, atol=1e-7)


def test_a_missing_file_is_an_input_error(tmp_path):
    path = tmp_path / "nope.png"
    with pytest.raises(InputError, match="nope.png"):
        read_image(path)
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"not a png")
    with pytest.raises(InputError, match="junk.png"):
        read_image(junk)
