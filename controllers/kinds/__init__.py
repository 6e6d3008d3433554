"""The registered controllers, one module each (:mod:`controllers.registry`).

Each module defines ``KIND``, a :class:`~controllers.registry.ControllerKind`:
the paper's three LMI designs (``hinf``, ``hinf_backlash``, ``robust_lq``, their
shared synthesis loop in :mod:`controllers.kinds.lmi`) and the PID baseline
(``pid``).
"""
