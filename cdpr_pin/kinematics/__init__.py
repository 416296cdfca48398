"""Kinematics core (thesis Ch. 2), one home per formula.

- :mod:`.spatial`: pose validation (``as_pose``), ``wrap_angle``, ``skew``, ``cross``, the RPY
  rotation entries (Eq. 2.1) and rotation angles.
- :mod:`.orientation`: parametrizations R(eps), H(eps) (Eq. 2.26), dH (Eq. 2.55),
  ``D(eps) = blockdiag(I, H)`` (Eq. 2.27, batched), ``convert`` / ``to_rpy`` / ``from_rpy``.
- :mod:`.cables`: the numpy reference of the cable and swivel-pulley geometry (Eqs. 2.10,
  2.18, 2.23, unit vectors 2.3-2.6) and of the time derivatives (2.34-2.46, 2.61-2.78),
  vectorized over poses and cables.
- :mod:`.closed_forms`: Jacobian rows (Eqs. 2.34-2.53) component-wise, without D products, and
  the second-order forms xi' (Eqs. 2.64, 2.72, 2.81).
- :mod:`.fast`: the one scalar single-pose kernel (``FastKinematics``, alias
  ``LeanKinematics``) behind ``robot.kinematics``, the DK rows and the locked-winch dynamics,
  tested against the reference.
- :mod:`.compiled` (optional numba): compiled twins of the fast kernel's rows, imported on
  first use when :data:`NUMBA` (importing numba costs ~0.2 s).
"""

import os
from importlib.util import find_spec

#: whether the optional compiled kernels serve the batch hot paths (numba installed and the
#: environment variable ``CDPR_PIN_NUMBA`` not ``0``); the numpy reference otherwise
NUMBA = find_spec("numba") is not None and os.environ.get("CDPR_PIN_NUMBA", "1") != "0"
