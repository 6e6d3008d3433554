"""belt-twin: a digital twin of a belt-drive positioning servo with backlash and friction.

The folders of ``twin``, from the bottom layer up (docs/architecture.md; import-linter
enforces the layers, ``[tool.importlinter]`` in pyproject.toml): ``scenario`` (the input),
``reduced`` (the paper's model) and ``plant`` (the MuJoCo twin), ``design`` (the design
problem handed to ``controllers``, without MuJoCo), ``runs`` (closed loops, the run folder),
``review`` and ``render`` (a run presented), ``validation``, then the studies ``paper``, ``convergence`` and ``calibration``, ``bench``, ``commands`` and ``cli``;
``presentation``, ``process`` and ``errors`` serve them all. ``controllers`` holds the LMI
designs and never imports ``twin``.
"""

from twin.process.blas import one_blas_thread as _one_blas_thread

_one_blas_thread()  # one BLAS thread in every process: the numbers do not depend on the count (twin.process.blas)
