"""The paper's simulation study (``fxtc reproduce``).

* :mod:`fxtc.study.cases` - the cases (:class:`fxtc.case.Case`) and the extras' settings;
* :mod:`fxtc.study.run` - one case, the pool of workers, :func:`reproduce`;
* :mod:`fxtc.study.report` - the Markdown reports, their prose in ``templates/``.

:mod:`fxtc.reproduce` re-exports these names.
"""

from __future__ import annotations

from fxtc.study.run import reproduce, run_case

__all__ = ["reproduce", "run_case"]
