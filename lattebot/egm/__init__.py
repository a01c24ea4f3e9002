"""EGM (ABB Externally Guided Motion) streaming: the sensor side of the UDP protocol.

Layers: :mod:`.axes` maps lattebot's chain order (radians) to ABB axes (degrees); :mod:`.messages`
encodes and decodes ``EgmRobot`` / ``EgmSensor`` with the protobuf classes of ``abb-robot-client``;
:mod:`.streamer` is the per-cycle logic (start checks, pacing, limits, safe stop) with no sockets;
:mod:`.sensor` is the UDP server around it; :mod:`.rapid` writes the controller's RAPID modules.
Nothing here imports MuJoCo (the virtual YuMi lives in :mod:`lattebot.sim.virtual_yumi`).
"""
