"""The sensor model (``dltlab.sensor``), pure: its DN statistics against the model on
constant and ramp images, its seeding, its storage per bit depth, the clip and the 8-bit
copy for JPEG.

Statistical tolerance: a sample's mean and variance are compared with the model within
Z standard errors, the errors estimated from the sample itself (the mean's sqrt(var / N),
the variance's sqrt((m4 - var^2) / N), m4 the fourth central moment). Z = 5 is a chance
below 1e-6 per comparison for a correct model; each case also shows that leaving out the
term it is built for (shot noise, read noise or quantisation) misses by more than Z
errors, so the tolerance is tight enough to see it."""

import numpy as np
import pytest

from dltlab import sensor
from dltlab.detect.image import as_float

Z = 5.0


def dn_of(stored, bit_depth):
    """The DN back from a stored image (the inverse of ``sensor.stored``)."""
    s = np.asarray(stored, np.int64)
    return s >> 4 if bit_depth == 12 else s


def model(level, s):
    """(mean, variance) of DN for a linear level: mean_e = level * full_well_e, variance
    in electrons mean_e + read_noise_e^2 + step_e^2 / 12, converted to DN."""
    dn_max = 2 ** s["bit_depth"] - 1
    g = dn_max / s["full_well_e"]                 # DN per electron
    mean_e = level * s["full_well_e"]
    return mean_e * g, g * g * (mean_e + s["read_noise_e"] ** 2) + 1 / 12


def sample_stats(dn):
    x = dn.astype(np.float64).ravel()
    n = x.size
    mean, var = x.mean(), x.var()
    m4 = ((x - mean) ** 4).mean()
    return mean, var, np.sqrt(var / n), np.sqrt((m4 - var * var) / n)


# (sensor, level, the term the case is built to show, the model's variance without it)
CASES = {
    "shot-16bit": ({"full_well_e": 20000, "read_noise_e": 2, "bit_depth": 16, "seed": 1}, 0.3, "shot"),
    "read-16bit": ({"full_well_e": 2000, "read_noise_e": 20, "bit_depth": 16, "seed": 2}, 0.1, "read"),
    # sigma about 0.8 DN: quantisation is 12 % of the variance, and the noise still spans a DN
    "quantisation-8bit": ({"full_well_e": 20000, "read_noise_e": 0, "bit_depth": 8, "seed": 3}, 0.195,
                          "quantisation"),
    "mixed-12bit": ({"full_well_e": 10000, "read_noise_e": 10, "bit_depth": 12, "seed": 4}, 0.5, "shot"),
}


def _without(term, level, s):
    g = (2 ** s["bit_depth"] - 1) / s["full_well_e"]
    mean_e = level * s["full_well_e"]
    return {"shot": g * g * s["read_noise_e"] ** 2 + 1 / 12, "read": g * g * mean_e + 1 / 12,
            "quantisation": g * g * (mean_e + s["read_noise_e"] ** 2)}[term]


@pytest.mark.parametrize("name", CASES)
def test_a_constant_image_has_the_models_mean_and_variance(name):
    s, level, term = CASES[name]
    stored = sensor.apply(np.full((1000, 1000), level), s, view=0)
    mean, var, se_mean, se_var = sample_stats(dn_of(stored, s["bit_depth"]))
    want_mean, want_var = model(level, s)
    assert abs(mean - want_mean) <= Z * se_mean, (mean, want_mean, se_mean)
    assert abs(var - want_var) <= Z * se_var, (var, want_var, se_var)
    assert abs(var - _without(term, level, s)) > Z * se_var      # the term is seen


def test_a_ramp_follows_the_photon_transfer_curve():
    """64 columns from 0.1 to 0.9 of full well, 20000 rows each: every column's mean and
    variance within Z errors of the model, and the variance in electrons against the mean
    in electrons a line of slope 1 (shot noise) and intercept read_noise_e^2 + step_e^2 / 12
    (64.1 e^2). Tolerances: 5 times the fit's spread over seeds 0..19 of this ramp (slope
    0.0030, intercept 5.3 e^2: measured with the loop of this test over those seeds)."""
    s = {"full_well_e": 5000, "read_noise_e": 8, "bit_depth": 12, "seed": 7}
    levels = np.linspace(0.1, 0.9, 64)
    dn = dn_of(sensor.apply(np.tile(levels, (20000, 1)), s, view=3), 12)
    e_per_dn = s["full_well_e"] / 4095
    means_e, vars_e = [], []
    for k, level in enumerate(levels):
        mean, var, se_mean, se_var = sample_stats(dn[:, k])
        want_mean, want_var = model(level, s)
        assert abs(mean - want_mean) <= Z * se_mean, (k, mean, want_mean)
        assert abs(var - want_var) <= Z * se_var, (k, var, want_var)
        means_e.append(mean * e_per_dn)
        vars_e.append(var * e_per_dn ** 2)
    slope, intercept = np.polyfit(means_e, vars_e, 1)
    want_intercept = s["read_noise_e"] ** 2 + e_per_dn ** 2 / 12
    assert abs(slope - 1) < 5 * 0.0030, slope
    assert abs(intercept - want_intercept) < 5 * 5.3, (intercept, want_intercept)    # read noise is seen


def test_the_noise_is_the_same_per_seed_and_view_and_differs_across_them():
    s = {"full_well_e": 10000, "read_noise_e": 5, "bit_depth": 16, "seed": 11}
    img = np.full((64, 64), 0.4)
    a = sensor.apply(img, s, view=5)
    assert np.array_equal(a, sensor.apply(img, s, view=5))
    assert not np.array_equal(a, sensor.apply(img, s, view=6))
    assert not np.array_equal(a, sensor.apply(img, {**s, "seed": 12}, view=5))
    assert np.array_equal(sensor.apply(img, s), sensor.apply(img, s, view=0))     # the check's view
    # the documented generator, drawn by hand
    rng = np.random.default_rng(np.random.SeedSequence([11, 5]))
    assert np.array_equal(sensor.stored(sensor.digital_numbers(img, s, rng), 16), a)


def test_a_uint16_render_is_its_linear_image():
    s = {"full_well_e": 10000, "read_noise_e": 5, "bit_depth": 12, "seed": 0}
    render = np.random.default_rng(0).integers(0, 65536, (50, 60)).astype(np.uint16)
    assert np.array_equal(sensor.apply(render, s, 2), sensor.apply(render / 65535.0, s, 2))


@pytest.mark.parametrize("bits,dtype", [(8, np.uint8), (12, np.uint16), (16, np.uint16)])
def test_bit_depths_have_their_range_and_dtype(bits, dtype):
    s = {"full_well_e": 3000, "read_noise_e": 10, "bit_depth": bits, "seed": 5}
    img = np.tile(np.linspace(0.0, 1.2, 300), (40, 1))     # black to beyond full white
    out = sensor.apply(img, s, 1)
    assert out.dtype == dtype
    dn = dn_of(out, bits)
    assert dn.min() == 0 and dn.max() == 2 ** bits - 1     # both ends of the range reached, and clipped
    if bits == 12:
        v = out.astype(np.int64)
        assert np.array_equal(v & 0xF, v >> 12)            # the top 4 bits repeated into the low 4


def test_twelve_bit_full_white_reads_65535_and_one():
    assert sensor.stored(np.array([0, 1, 2048, 4095]), 12).tolist() == [0, 16, 32776, 65535]
    s = {"full_well_e": 1000, "read_noise_e": 3, "bit_depth": 12, "seed": 0}
    out = sensor.apply(np.full((10, 10), 1.5), s)           # overexposed: every pixel clips
    assert out.dtype == np.uint16 and (out == 65535).all()
    assert (as_float(out) == 1.0).all()                     # full white reads 1.0, as the render's does


def test_left_bit_replication_is_within_one_of_linear_scaling():
    """PNG 1.2 section 9.1: replication "is never off by more than one" from
    round(DN * 65535 / 4095)."""
    dn = np.arange(4096)
    assert np.abs(sensor.stored(dn, 12).astype(int) - np.rint(dn * 65535 / 4095)).max() <= 1


def test_the_black_world_gets_rectified_read_noise():
    """The clip at 0 (module docstring): 0 electrons with read noise sigma read, on
    average, sigma / sqrt(2 pi) electrons (here 1 DN = 1 electron)."""
    s = {"full_well_e": 65535, "read_noise_e": 20, "bit_depth": 16, "seed": 9}
    dn = sensor.apply(np.zeros((1000, 1000)), s).astype(np.float64)
    mean, _, se_mean, _ = sample_stats(dn)
    assert abs(mean - 20 / np.sqrt(2 * np.pi)) <= Z * se_mean + 0.5 / 1000   # + rounding's half DN / 1000
    assert abs(np.mean(dn == 0) - 0.5) < 0.01                                # half the pixels clip to 0


def test_the_8bit_copy_for_jpeg():
    assert sensor.to_8bit(np.array([0, 128, 257, 65535], np.uint16)).tolist() == [0, 0, 1, 255]
    u8 = np.array([0, 7, 255], np.uint8)
    assert sensor.to_8bit(u8) is u8
    dn = np.arange(4096)
    got = sensor.to_8bit(sensor.stored(dn, 12)).astype(int)
    assert np.abs(got - np.rint(dn * 255 / 4095)).max() <= 1
    with pytest.raises(ValueError):
        sensor.to_8bit(np.zeros(3))


def test_the_record_names_the_model_storage_and_generator():
    s = {"full_well_e": 20000, "read_noise_e": 5, "bit_depth": 12, "seed": 3}
    r = sensor.record(s, view=4)
    assert {k: r[k] for k in s} == s and r["view"] == 4
    assert r["model"] == sensor.MODEL and r["storage"] == sensor.STORAGE[12] and "SeedSequence" in r["rng"]
    assert r["electrons_per_dn"] == pytest.approx(20000 / 4095)
    assert "view" not in sensor.record(s)
    assert set(sensor.STORAGE) == {8, 12, 16}
    with pytest.raises(ValueError):
        sensor.stored(np.zeros(3, int), 10)
