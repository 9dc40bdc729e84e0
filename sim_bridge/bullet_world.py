"""
The PyBullet world of the simulated biped: physics server, ground and robot body.

:func:`build_world` connects a physics client, sets gravity, time step and
friction model, loads the ground plane and the URDF built from a
:class:`~sim_bridge.config.SimConfig`, disables the default joint motors
(the joints are driven by TORQUE_CONTROL) and sets the contact coefficients.
:class:`BulletWorld` holds the ids and joint / link indices found in the body.
"""

from dataclasses import dataclass
import os
import tempfile

import numpy as np

from sim_bridge.config import SimConfig
from sim_bridge.urdf_model import build_urdf, leg_link_names, PLANAR_JOINTS


def import_pybullet():
    """Return the ``pybullet`` and ``pybullet_data`` modules (a clear error if missing)."""
    try:
        import pybullet
        import pybullet_data
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            'sim_bridge needs pybullet: pip install pybullet==3.2.7') from exc
    return pybullet, pybullet_data


@dataclass(frozen=True)
class BulletWorld:
    """
    Ids and indices of the robot in one PyBullet client.

    Attributes
    ----------
    client, plane, body : int
        Physics client, ground plane body and robot body.
    planar : list of int
        Joint indices of the planar base sliders and hinge (x, z, pitch).
    actuated : list of int
        Joint indices of the actuated joints, in the config's joint order.
    all_joints : list of int
        ``planar + actuated``.
    trunk_link : int
        Link index of the trunk.
    leg_links : list of int
        Link indices thigh_l, shank_l, thigh_r, shank_r.
    shank_links : set of int
        The links carrying the feet (their contacts are foot contacts).
    bad_contact_links : set of int
        Trunk and thighs: their touching the ground is a fall.
    state_links : list of int
        Trunk and leg links, whose states make the whole-robot CoM.
    mass_fractions : list of float
        Mass fraction of each of ``state_links`` (the slider links are left out).

    """

    client: int
    plane: int
    body: int
    planar: list
    actuated: list
    all_joints: list
    trunk_link: int
    leg_links: list
    shank_links: set
    bad_contact_links: set
    state_links: list
    mass_fractions: list


def build_world(p, pybullet_data, config: SimConfig, gui: bool = False) -> BulletWorld:
    """
    Connect a PyBullet client and load the ground and the robot of ``config`` into it.

    Parameters
    ----------
    p, pybullet_data : module
        From :func:`import_pybullet`.
    config : SimConfig
        Robot parameters (the URDF is built from them).
    gui : bool
        Open the PyBullet GUI instead of the headless DIRECT server.

    Returns
    -------
    BulletWorld

    """
    client = p.connect(p.GUI if gui else p.DIRECT)
    if client < 0:
        raise RuntimeError('could not connect to a PyBullet physics server')
    cid = client
    p.setGravity(0.0, 0.0, -config.gravity, physicsClientId=cid)
    p.setTimeStep(config.time_step, physicsClientId=cid)
    # Pyramid friction: with the normal along z Bullet's friction directions
    # are world x and y, so |F_x| <= mu F_z holds exactly for planar motion,
    # and the step is ~2x faster than with the cone.
    p.setPhysicsEngineParameter(enableConeFriction=0, physicsClientId=cid)
    plane = p.loadURDF(os.path.join(pybullet_data.getDataPath(), 'plane.urdf'),
                       physicsClientId=cid)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, 'biped.urdf')
        with open(path, 'w') as handle:
            handle.write(build_urdf(config))
        body = p.loadURDF(path, useFixedBase=True,
                          flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
    index = {}
    for j in range(p.getNumJoints(body, physicsClientId=cid)):
        info = p.getJointInfo(body, j, physicsClientId=cid)
        index[info[1].decode()] = j
        index['link:' + info[12].decode()] = j
    planar = [index[n] for n in PLANAR_JOINTS]
    actuated = [index[n] for n in config.joint_names]
    all_joints = planar + actuated
    trunk_link = index['link:trunk']
    leg_links = [index['link:' + n] for side in ('left', 'right')
                 for n in leg_link_names(side)]  # thigh_l, shank_l, thigh_r, shank_r
    masses = np.array([config.trunk_mass, config.thigh_mass, config.shank_mass,
                       config.thigh_mass, config.shank_mass])
    p.setJointMotorControlArray(body, all_joints, p.VELOCITY_CONTROL,
                                forces=[0.0] * len(all_joints), physicsClientId=cid)
    for link in [-1] + list(range(p.getNumJoints(body, physicsClientId=cid))):
        # Bullet multiplies the two bodies' coefficients: robot 1.0 x ground mu.
        p.changeDynamics(body, link, lateralFriction=1.0, restitution=0.0,
                         rollingFriction=0.0, spinningFriction=0.0,
                         linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                         physicsClientId=cid)
    p.changeDynamics(plane, -1, lateralFriction=config.ground_friction,
                     restitution=0.0, physicsClientId=cid)
    return BulletWorld(
        client=client, plane=plane, body=body, planar=planar, actuated=actuated,
        all_joints=all_joints, trunk_link=trunk_link, leg_links=leg_links,
        shank_links={leg_links[1], leg_links[3]},
        bad_contact_links={trunk_link, leg_links[0], leg_links[2]},
        state_links=[trunk_link] + leg_links,
        # Slider links (2 g) are left out of the whole-robot CoM.
        mass_fractions=(masses / masses.sum()).tolist())
