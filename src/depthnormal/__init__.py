"""depthnormal: differentiable depth-normal geometry (Yang et al., AAAI 2018).

The core library, importing only torch, kornia and numpy:

* the layers and camera helpers of :mod:`depthnormal.geometry`, re-exported here
  (``depthnormal.depth_to_normal``, ``depthnormal.inverse_warp``, ...);
* :mod:`depthnormal.losses` -- the paper's losses and its multi-scale objective;
* :mod:`depthnormal.metrics` -- KITTI-protocol depth metrics and normal errors;
* :mod:`depthnormal.viz` -- depth and normal maps as pictures;
* :func:`inpaint_depth` / :func:`fill_invalid_depth` -- dense depth from sparse or holey depth;
* :func:`disable_checks` / :func:`set_checks` -- skip the value checks (no host synchronization).

Beside it, :mod:`depthnormal.synthetic` renders video with exact ground truth and
:mod:`depthnormal.sfm` is the paper's training pipeline; neither is imported here.
"""

from depthnormal import _checks, geometry, inpaint, losses, metrics, viz
from depthnormal._checks import *  # noqa: F403
from depthnormal.geometry import *  # noqa: F403
from depthnormal.inpaint import *  # noqa: F403

__version__ = "0.2.0.dev0"

__all__ = [*geometry.__all__, *inpaint.__all__, *_checks.__all__, "__version__", "losses", "metrics", "viz"]
