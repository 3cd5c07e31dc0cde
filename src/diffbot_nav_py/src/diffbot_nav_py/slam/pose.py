"""Transitional alias: the 2-D pose algebra lives in :mod:`diffbot_base.geometry`; import it from
there. Only ``localization/global_search.py`` and its test still import this module; delete it
once they switch."""
from diffbot_base.geometry import compose, inverse, relative  # noqa: F401
