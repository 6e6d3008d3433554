"""Rerun session review: a run folder's results as one recording, ``session.rrd``.

May use ``runs`` and everything below it and ``presentation``; Rerun is imported here only.

:func:`write_session` reads a run folder (docs/run-folder.md, *What a run leaves
behind*) and writes ``session.rrd`` (application id ``belt_twin``) with its
default blueprint inside, plus the same blueprint as ``session.rbl`` beside
it. :func:`inspect_session` reads a recording back with
``rerun.chunk.RrdReader`` and says what it holds. Rerun is imported here and
by the renderer only; the physics and the synthesis never log.

Entity tree (``<plant>`` is ``twin`` or ``reduced``; one entity per signal so
that a plot can pick any set of series):

``/reference``
    The reference ``ref`` of the run (the same for every trajectory).
``/<plant>/<controller>/<case>/<signal>``
    Every trajectory column but ``t`` and ``ref``: ``load_angle``
    (``theta_l``), ``drive_angle`` (``theta_d``), ``load_speed``, ``drive_speed``,
    ``input_torque`` (``tau``), ``backlash_angle``, ``friction_drive``
    (``friction_d``), ``friction_load`` (``friction_l``).
``/mismatch/<controller>/<case>/<signal>``
    Twin minus reduced model for every controller and case run on both, on
    the twin's time grid (the reduced model linearly interpolated onto it
    when its samples are elsewhere; the overlap of the two records only).
``/mechanism/<case>/<controller>/<body>/<joint>/geoms/...``
    The twin's mechanism in 3D from the compiled ``scene.xml``: the frame and
    the drawn belt path under ``frame/``, each body's discs, pulleys and
    markers under its hinge, whose rotation follows the twin's trajectory
    (:func:`joint_angles`) at ``POSE_RATE_HZ`` (50) poses per second of
    simulated time; geometry logged once, static. One mechanism per
    controller, side by side.
``/camera/<case>/<controller>`` or ``/camera/<name>``
    Rendered frames: each MP4 in the run folder's ``video/`` (or its top
    level) as an ``AssetVideo`` with a frame reference per frame. A video
    named like a trajectory (``<controller>__twin__<case>.mp4``) sits under
    its case and controller. The video's presentation time is taken as the
    simulated time.
``/documents/summary``, ``/documents/report``
    The scenario, the controllers and the metric table as markdown, and the
    run's ``report.md`` when present. ``/figures/<name>``: the PNG figures.

Every time series is on the duration timeline ``time`` (s). Recording
properties: ``scenario`` (every parameter), ``controller_<name>`` (gains,
objective gamma, status, certificate, ...), ``metrics_<controller>``.
"""


# The package re-exports the names of its modules: ``from twin.review import X`` as before the split.
# ruff: noqa: F401
from twin.presentation.palette import controller_rgb
from twin.review.blueprint import session_blueprint
from twin.review.documents import summary_markdown
from twin.review.inputs import (APPLICATION_ID, REFERENCE_ENTITY, REPORT_ENTITY, SIGNALS, SUMMARY_ENTITY,
                                TIMELINE, ReviewInputs, Signal, mechanism_entity, mismatch_entity,
                                read_inputs, run_entity)
from twin.review.inspect import EntitySummary, SessionSummary, ViewSummary, inspect_session, read_scalar_series
from twin.review.mechanism import (Link, Mechanism, Shape, _rotate, joint_angles, load_mechanism,
                                   mechanism_from_model)
from twin.review.mismatch import Mismatch, mismatch, mismatches
from twin.review.session import POSE_RATE_HZ, _camera_entities, controller_colour, pose_samples, write_session
