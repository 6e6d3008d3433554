"""The MuJoCo twin: the MJCF assets, the builder that writes the scenario into them, the physics
in domain words and the encoders (the dm_control environment on it is ``twin.engine``'s).

May use ``twin.scenario`` and MuJoCo; never the reduced model, nor what presents results.
"""
