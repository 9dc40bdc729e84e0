"""
URDF of the planar 4-DoF biped, generated from a SimConfig.

Kinematic tree (fixed world base)::

    world --slider_x (prismatic x)--> slider_x_link --slider_z (prismatic z)-->
    slider_z_link --trunk_pitch (continuous y)--> trunk
    trunk --left_hip (y)--> left_thigh --left_knee (y)--> left_shank (+ foot sphere)
    trunk --right_hip (y)--> right_thigh --right_knee (y)--> right_shank (+ foot sphere)

The two slider links are near-massless (1 g); they enforce the planar motion
(x, z, pitch). The trunk frame is at the hip axis, the trunk CoM at
``(trunk_com_offset_x, trunk_com_offset_z)`` in it (0 by default); the joint zero
positions follow docs/conventions.md (thigh along the trunk's -z, straight
knee). Inertias are written explicitly; load with
``flags=p.URDF_USE_INERTIA_FROM_FILE`` or PyBullet recomputes them from the
collision shapes (docs/simulation.md).
"""

from sim_bridge.config import SimConfig

SLIDER_MASS = 1e-3  # [kg] near-massless planar-joint links
SLIDER_INERTIA = 1e-6  # [kg m^2]
PLANAR_JOINTS = ('slider_x', 'slider_z', 'trunk_pitch')


def _inertial(mass: float, ixx: float, iyy: float, izz: float, z: float = 0.0,
              x: float = 0.0) -> str:
    return (f'<inertial><origin xyz="{x:.9g} 0 {z:.9g}" rpy="0 0 0"/><mass value="{mass:.9g}"/>'
            f'<inertia ixx="{ixx:.9g}" ixy="0" ixz="0" iyy="{iyy:.9g}" iyz="0" '
            f'izz="{izz:.9g}"/></inertial>')


def _rod_inertial(mass: float, length: float, radius: float, com_fraction: float) -> str:
    """Uniform cylinder along -z (inertia about its CoM), CoM at ``-com_fraction * l``."""
    i_perp = mass * (3.0 * radius ** 2 + length ** 2) / 12.0
    i_axial = 0.5 * mass * radius ** 2
    return _inertial(mass, i_perp, i_perp, i_axial, -com_fraction * length)


def _cylinder_visual(length: float, radius: float, rgba: str) -> str:
    return (f'<visual><origin xyz="0 0 {-length / 2:.9g}"/><geometry>'
            f'<cylinder radius="{radius:.9g}" length="{length:.9g}"/></geometry>'
            f'<material name="m{rgba.replace(" ", "_")}"><color rgba="{rgba}"/></material>'
            '</visual>')


def leg_link_names(side: str) -> tuple:
    """URDF link names (thigh, shank) of one side ('left' or 'right')."""
    return (f'{side}_thigh', f'{side}_shank')


def build_urdf(cfg: SimConfig) -> str:
    """
    Return the URDF text of the biped described by ``cfg``.

    The joint names are ``cfg.joint_names`` (left hip, left knee, right hip,
    right knee order).
    """
    sx, sy, sz = cfg.trunk_size
    j = cfg.trunk_pitch_inertia
    # Pitch inertia J about y; roll/yaw values only need to be plausible
    # (triangle inequality) since those axes are constrained.
    trunk = (
        '<link name="trunk">'
        + _inertial(cfg.trunk_mass, j, j, 0.5 * j, z=cfg.trunk_com_offset_z,
                    x=cfg.trunk_com_offset_x)
        + f'<visual><geometry><box size="{sx:.9g} {sy:.9g} {sz:.9g}"/></geometry>'
        '<material name="trunk_blue"><color rgba="0.25 0.45 0.8 1"/></material></visual>'
        f'<collision><geometry><box size="{sx:.9g} {sy:.9g} {sz:.9g}"/></geometry></collision>'
        '</link>')
    slider = _inertial(SLIDER_MASS, SLIDER_INERTIA, SLIDER_INERTIA, SLIDER_INERTIA)
    parts = [
        '<?xml version="1.0"?>',
        '<robot name="hip_reflex_biped">',
        '<link name="world"/>',
        f'<link name="slider_x_link">{slider}</link>',
        f'<link name="slider_z_link">{slider}</link>',
        trunk,
        '<joint name="slider_x" type="prismatic"><parent link="world"/>'
        '<child link="slider_x_link"/><axis xyz="1 0 0"/>'
        '<limit lower="-1000" upper="1000" effort="0" velocity="1000"/></joint>',
        '<joint name="slider_z" type="prismatic"><parent link="slider_x_link"/>'
        '<child link="slider_z_link"/><axis xyz="0 0 1"/>'
        '<limit lower="-1000" upper="1000" effort="0" velocity="1000"/></joint>',
        '<joint name="trunk_pitch" type="continuous"><parent link="slider_z_link"/>'
        '<child link="trunk"/><axis xyz="0 1 0"/></joint>',
    ]
    names = cfg.joint_names
    r = cfg.leg_radius
    for side, sign, hip_name, knee_name in (('left', 1.0, names[0], names[1]),
                                            ('right', -1.0, names[2], names[3])):
        thigh, shank = leg_link_names(side)
        l1, l2 = cfg.thigh_length, cfg.shank_length
        parts.append(
            f'<link name="{thigh}">'
            + _rod_inertial(cfg.thigh_mass, l1, r, cfg.thigh_com_fraction)
            + _cylinder_visual(l1, r, '0.85 0.45 0.2 1')
            + f'<collision><origin xyz="0 0 {-l1 / 2:.9g}"/><geometry>'
            f'<capsule radius="{r:.9g}" length="{l1:.9g}"/></geometry></collision>'
            '</link>')
        parts.append(
            f'<link name="{shank}">'
            + _rod_inertial(cfg.shank_mass, l2, r, cfg.shank_com_fraction)
            + _cylinder_visual(l2, r, '0.2 0.7 0.35 1')
            + f'<visual><origin xyz="0 0 {-l2:.9g}"/><geometry>'
            f'<sphere radius="{cfg.foot_radius:.9g}"/></geometry>'
            '<material name="foot_grey"><color rgba="0.2 0.2 0.2 1"/></material></visual>'
            f'<collision><origin xyz="0 0 {-l2:.9g}"/><geometry>'
            f'<sphere radius="{cfg.foot_radius:.9g}"/></geometry></collision>'
            '</link>')
        parts.append(
            f'<joint name="{hip_name}" type="revolute"><parent link="trunk"/>'
            f'<child link="{thigh}"/><origin xyz="0 {sign * cfg.hip_half_width:.9g} 0"/>'
            '<axis xyz="0 1 0"/>'
            '<limit lower="-3.1" upper="3.1" effort="1000" velocity="100"/></joint>')
        parts.append(
            f'<joint name="{knee_name}" type="revolute"><parent link="{thigh}"/>'
            f'<child link="{shank}"/><origin xyz="0 0 {-l1:.9g}"/><axis xyz="0 1 0"/>'
            '<limit lower="0.0" upper="3.0" effort="1000" velocity="100"/></joint>')
    parts.append('</robot>')
    return '\n'.join(parts) + '\n'
