"""Analysis of the closed loop: spectrum, gains, LMI certificates, the paper's claims.

Modules: :mod:`.robin` (the PDE's analytic references), :mod:`.spectrum`, :mod:`.gains`
(frequency responses, H∞), :mod:`.lmi` (solved-then-verified LMI certificates),
:mod:`.paper` (the paper's claims), :mod:`.certificate` (:func:`certify`). Nothing heavy is
imported here; cvxpy is imported only when an LMI is solved.
"""

from __future__ import annotations

__all__: list[str] = []
