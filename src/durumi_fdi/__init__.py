"""durumi-fdi: control-surface fault detection and isolation from flight logs.

The method follows Kim et al., "Fault detection and isolation of DURUMI-II using similarity measure"
(J. Mech. Sci. Tech., 2009): trim monitoring in level flight, frequency-domain equation-error
estimation of stability and control derivatives, fuzzy similarity to normal and fault references,
and the stuck position from a trim table.
"""

from durumi_fdi.errors import DurumiError
from durumi_fdi.flight import Channel, Flight

__version__ = "0.1.0"

__all__ = ["Channel", "DurumiError", "Flight", "__version__"]
