"""Support code of the test suite, imported by the tests as ``support.<module>`` (not collected by pytest).

- ``oracles``: the paper's equations written out again, independently of ``twin`` (dead zone,
  Stribeck curve, LuGre bristle rate, friction torque, implicitfast's step matrices);
- ``sweeps``: the triangle torque sweep the twin's transmission tests drive;
- ``checkout``: ``python -m twin`` of the checkout under test in a subprocess.
"""
