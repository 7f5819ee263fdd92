"""optimize: gradient-based design of consecutive speed-control hump layouts.

Built on jaxhump: the layout (hump period width, duty ratio, optionally height) is tuned
with optax so that the band of bad vibration leaves the legal speed range, and the result
is verified by a dense forward scan of the exact model.
"""

import jaxhump  # noqa: F401  (switches on float64 before anything is traced)

from ._design import DesignReport as DesignReport
from ._design import design as design
from ._design import objective_map as objective_map
from ._objective import Objective as Objective
from ._problem import VARIABLES as VARIABLES
from ._problem import DesignProblem as DesignProblem
from ._problem import from_box as from_box
from ._problem import to_box as to_box
from ._search import SearchResult as SearchResult
from ._search import search as search
from ._search import start_points as start_points
from ._verify import Verification as Verification
from ._verify import largest_lyapunov as largest_lyapunov
from ._verify import scan_metric as scan_metric
from ._verify import verify as verify
