"""A camera's sensor applied to a render (``camera.sensor`` of a scene file): pure numpy.

The render is linear light, full white 1.0 (16-bit PNG, 'Raw' view transform:
``blender.render``). The model, per pixel, with the scene's ``full_well_e``,
``read_noise_e`` and ``bit_depth``:

    mean_e = linear * full_well_e                     (linear clipped below at 0)
    e      = Poisson(mean_e) + Normal(0, read_noise_e)  photon shot noise, then read noise
    DN     = round(e / full_well_e * (2**bit_depth - 1)), clipped to [0, 2**bit_depth - 1]

so one DN is ``full_well_e / (2**bit_depth - 1)`` electrons, and away from the clip the
DN have mean ``mean_e`` and variance ``mean_e + read_noise_e**2 + step_e**2 / 12`` in
electrons (``step_e`` the electrons of one DN; the last term is uniform quantisation, true
where the noise spans a DN or more). ``round`` is numpy's (half to even).

The clip is the converter's range: a sensor reports no charge above its full well and no
negative count. It is not undone. It biases what lies within a few read-noise sigmas of
either end: the black world's pixels, 0 electrons, get read noise rectified to a mean of
``read_noise_e / sqrt(2 pi)`` electrons (a real camera adds a black-level pedestal to keep
that noise; here black stays 0, which is what the detectors and the render assume), and a
saturated target's core reads full white. A linear value above 1 (a float image) saturates.

A uint16 render is the linear image quantised to 16 bits first: that adds 1 / 65535**2 / 12
of variance in linear units, negligible beside any sensor's.

Storage of the DN: 8-bit as uint8 (an 8-bit PNG); 16-bit as uint16; 12-bit as uint16 by
the PNG specification's left bit replication (PNG 1.2, section 9.1 "Sample depth
scaling": the 12 bits shifted to the top and their top 4 bits repeated into the open
ones, ``DN << 4 | DN >> 8``), so 4095 reads 65535 and full white still reads 1.0 where an
image is read as DN / 65535 (``detect.image.as_float``). ``STORAGE`` names the rule, and
the record (``record``) carries it into the truth and the report.

Seeding: the noise of a view is drawn from ``numpy.random.default_rng(SeedSequence([seed,
view]))``: the same for the same (sensor seed, view) whatever the workers or shards,
different between views. The check uses view 0.

An 8-bit copy for JPEG (``to_8bit``): a uint16 image divided by 257 and rounded (65535
becomes 255 exactly, a 12-bit image's DN become round(DN * 255 / 4095) to within one), a
uint8 one unchanged; linear in light, no gamma, like the PNGs.
"""

import numpy as np

MODEL = "poisson shot noise + gaussian read noise + uniform quantisation"
STORAGE = {8: "uint8: DN (0..255)", 12: "uint16: DN << 4 | DN >> 8 (PNG 1.2 section 9.1 left bit replication, "
                                        "4095 -> 65535)", 16: "uint16: DN (0..65535)"}
RNG = "numpy.random.default_rng(numpy.random.SeedSequence([seed, view]))"
UINT16_TO_UINT8 = 257        # 65535 / 255: full white to full white


def rng_for(seed, view=0):
    """The generator of a view's noise (module docstring, "Seeding")."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(view)]))


def linear_of(image):
    """An image as linear floats (full white 1.0): uint16 / 65535, uint8 / 255, floats as they are."""
    img = np.asarray(image)
    if img.dtype == np.uint16:
        return img.astype(np.float64) / 65535.0
    if img.dtype == np.uint8:
        return img.astype(np.float64) / 255.0
    return img.astype(np.float64)


def digital_numbers(linear, sensor, rng):
    """The DN (int64, 0..2**bit_depth - 1) of a linear image through ``sensor``
    ({full_well_e, read_noise_e, bit_depth}), the noise drawn from ``rng``."""
    full_well_e = float(sensor["full_well_e"])
    dn_max = 2 ** int(sensor["bit_depth"]) - 1
    mean_e = np.clip(linear, 0.0, None) * full_well_e
    e = rng.poisson(mean_e).astype(np.float64)
    if sensor["read_noise_e"] > 0:
        e += rng.normal(0.0, float(sensor["read_noise_e"]), size=e.shape)
    return np.clip(np.rint(e * (dn_max / full_well_e)), 0, dn_max).astype(np.int64)


def stored(dn, bit_depth):
    """DN as stored in the image (module docstring, "Storage")."""
    dn = np.asarray(dn, np.int64)
    if bit_depth == 8:
        return dn.astype(np.uint8)
    if bit_depth == 12:
        return ((dn << 4) | (dn >> 8)).astype(np.uint16)
    if bit_depth == 16:
        return dn.astype(np.uint16)
    raise ValueError(f"bit_depth must be 8, 12 or 16; got {bit_depth!r}")


def apply(image, sensor, view=0):
    """The stored image (uint8 for 8 bits, else uint16) of a render ``image`` (linear
    floats or the uint16 render) through ``sensor`` (``Scene.sensor``: full_well_e,
    read_noise_e, bit_depth, seed) for ``view``."""
    dn = digital_numbers(linear_of(image), sensor, rng_for(sensor.get("seed", 0), view))
    return stored(dn, int(sensor["bit_depth"]))


def record(sensor, view=None):
    """The sensor as the truth and the report record it: its parameters, the noise model,
    the storage rule and the generator (with ``view``, the view whose noise it drew)."""
    b = int(sensor["bit_depth"])
    out = {"full_well_e": sensor["full_well_e"], "read_noise_e": sensor["read_noise_e"], "bit_depth": b,
           "seed": int(sensor.get("seed", 0)), "model": MODEL, "storage": STORAGE[b],
           "electrons_per_dn": float(sensor["full_well_e"]) / (2 ** b - 1), "rng": RNG}
    if view is not None:
        out["view"] = int(view)
    return out


def to_8bit(image):
    """An 8-bit copy of a stored image, for JPEG (module docstring): uint16 / 257 rounded,
    uint8 unchanged."""
    img = np.asarray(image)
    if img.dtype == np.uint8:
        return img
    if img.dtype != np.uint16:
        raise ValueError(f"an 8-bit copy is made of a uint8 or uint16 image; got {img.dtype}")
    return np.rint(img.astype(np.float64) / UINT16_TO_UINT8).astype(np.uint8)
