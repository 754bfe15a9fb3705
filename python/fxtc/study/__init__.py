"""The paper's simulation study (``fxtc reproduce``).

* :mod:`fxtc.study.cases` - the cases (:class:`fxtc.case.Case`) and the extras' settings;
* :mod:`fxtc.study.run` - one case, the pool of workers, :func:`reproduce`;
* :mod:`fxtc.study.engine` - the Monte Carlo and the fixed-time sweep through the ensemble
  engine (full-length runs);
* :mod:`fxtc.study.report` - the Markdown reports, their prose in ``templates/``.

:mod:`fxtc.reproduce` re-exports these names. The studies of the paper's claims are
:mod:`fxtc.claims` (``fxtc claims``), the one extra command the study names.
"""

from __future__ import annotations

from fxtc.study.run import reproduce, run_case

__all__ = ["reproduce", "run_case"]
