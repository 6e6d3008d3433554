"""The MuJoCo twin: the MJCF assets, the builder that writes the scenario into them, the physics
in domain words, the encoders and the dm_control environment.

May use ``twin.scenario``, MuJoCo and dm_control; never the reduced model, nor what presents results.
"""
