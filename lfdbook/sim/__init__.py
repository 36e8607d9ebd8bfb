"""The simulated robots (MuJoCo) and their offline 3-D export.

* :mod:`~lfdbook.sim.arm` -- the tour's planar two-link arm.
* :mod:`~lfdbook.sim.adroit` -- the Adroit Hammer task (Section 5.3.2).
* :mod:`~lfdbook.sim.ur10` -- a UR10 opening a bottle (Section 5.3.3).
* :mod:`~lfdbook.sim.baxter` -- the Baxter of Sections 4.4.5-4.4.6: kinematics, contacts, camera.
* :mod:`~lfdbook.sim.meshcat_scene` -- a MuJoCo model and a recorded trajectory as one HTML page.
"""
