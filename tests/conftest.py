"""Test-wide JAX settings (issue 12.6): the package sets nothing on import, so the tests
set what the CLI and the run functions set (`transient.configure_jax`: float64,
equinox's runtime errors as NaN, XLA's CPU options), before any test module imports JAX or equinox, and
strict dtype promotion on top: an implicit int/float or float32/float64 mix in the
jitted code is an error here, not a silent cast."""

import os

os.environ.setdefault("EQX_ON_ERROR", "nan")
# the suite's runs are not the user's: no timing samples in the user's cache (the dry
# run's calibration, transient.runner._calibration; its own test switches it on)
os.environ["VISCOROLL_TIMINGS"] = "off"

import transient  # noqa: E402

transient.configure_xla()  # XLA's CPU options, as every entry point sets them (before JAX starts)

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_dtype_promotion", "strict")
