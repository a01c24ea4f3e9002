"""The real cell's network interfaces, computer side: EGM streaming, the grippers over RWS, the camera.

EGM (ABB Externally Guided Motion): :mod:`.axes` lays lattebot's chain order (radians) out as EGM's
ABB axes (degrees, via :mod:`lattebot.robot.abb_axes`); :mod:`.messages` encodes and decodes
``EgmRobot`` / ``EgmSensor`` with the protobuf classes of ``abb-robot-client``; :mod:`.streamer` is
the per-cycle logic (start checks, pacing, limits, safe stop) with no sockets; :mod:`.sensor` is
the UDP server around it; :mod:`.rapid` writes the controller's RAPID modules; :mod:`.command` is
``lattebot egm``. :mod:`.rws_gripper` drives the SmartGrippers over Robot Web Services and
:mod:`.camera` reads the overhead camera's frames over HTTP.

Nothing here imports MuJoCo; the virtual YuMi that plays the other end lives in
:mod:`lattebot.sim.virtual_yumi`.
"""
