"""The paper's reproduction (``belt-twin reproduce``): the three designs run on both plants, the
paper's claims judged, Figures 5-8 and ``report.md``.

May use ``engine``, ``runs`` and everything below them (not ``validation``), ``review``, ``render`` and ``presentation``.
"""
