"""Per-frame warping baselines (MLS, TPS) and temporal landmark filters."""

from tssw.baselines.filters import OneEuroFilter, moving_average
from tssw.baselines.mls import mls_field
from tssw.baselines.tps import tps_field

__all__ = ["OneEuroFilter", "mls_field", "moving_average", "tps_field"]
