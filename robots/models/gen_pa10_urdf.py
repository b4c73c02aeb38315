#!/usr/bin/env python3
"""Writes pa10_7c.urdf and pa10_6c.urdf next to this script.

The URDFs are the product; this script keeps their numbers consistent: every inertia is
derived from the primitive shape it belongs to (solid cylinder, box, sphere of the stated
mass), combined with the parallel-axis theorem where a link has more than one primitive.
Edit the tables here and run `python3 gen_pa10_urdf.py`, then commit both outputs.
"""
import math
import os

PI = math.pi

SOURCES = """\
  Sources of the kinematic and mass data (DESIGN.md section 7):
    [ORV] OpenRAVE src/robots/pa10.kinbody.xml
    [CHO] Choreonoid share/model/PA10/PA10.body
    [HRP] OpenHRP3 sample/model/PA10/pa10.main.wrl
    [MBD] MBDyn tests/invdyn/pa10 (DH table after Fumagalli, Gaias and Masarati, IDETC 2007)
    [LAAS] LAAS libmove3d include/arm_models/pa10Const.h (PA-10-6C lengths and limits)
  Published inertia tensors are placeholders almost everywhere, so every inertia here is
  derived from the link's primitive shape(s) of the stated mass (gen_pa10_urdf.py).
  Geometry (radii, housing sizes) is a primitive approximation chosen here, not published data.
  Joint efforts: the sources give rated MOTOR torques only (4.64, 4.64, 2.0, 2.0, 0.29, 0.29,
  0.29 N m for S1..W2); effort = rated motor torque x 50, an assumed reduction ratio (not
  published), which holds the arm against gravity with margin."""

TOOL = """\
  The tool (paper Fig. 6): a plate on the flange (60 x 60 x 10 mm, aluminium), a rod of 100 mm
  forward along the tool axis (flange z) from the plate (radius 6 mm, aluminium), and the white
  tip marker sphere (radius 12 mm) centred at the rod's end. Link `tip` is the marker centre;
  link `camera_mount` (origin = marker centre) is the frame the camera pair is mounted on.
  Tool masses: from the volumes at 2.7 g/cm3 (aluminium) and 1.4 g/cm3 (POM marker)."""


def cyl(m, r, h):
    """Principal inertia of a solid cylinder along its local z."""
    return (m * (3 * r * r + h * h) / 12, m * (3 * r * r + h * h) / 12, m * r * r / 2)


def box(m, x, y, z):
    return (m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12)


def sphere(m, r):
    i = 2 * m * r * r / 5
    return (i, i, i)


class Prim:
    """A primitive of a link: kind, size, position (z offset only, or any xyz), axis."""

    def __init__(self, kind, size, xyz=(0, 0, 0), along="z", mass=0.0, material="arm"):
        self.kind, self.size, self.xyz, self.along = kind, size, xyz, along
        self.mass, self.material = mass, material

    def rpy(self):
        return "1.5707963267949 0 0" if self.along == "y" else "0 0 0"

    def inertia_link(self):
        """Inertia about the primitive's centre, in link axes (diagonal: axes are aligned)."""
        if self.kind == "cylinder":
            r, h = self.size
            ixx, iyy, izz = cyl(self.mass, r, h)
            if self.along == "y":  # the cylinder's axis is the link's y
                return (ixx, izz, iyy)
            return (ixx, iyy, izz)
        if self.kind == "box":
            return box(self.mass, *self.size)
        return sphere(self.mass, self.size[0])

    def geometry(self):
        if self.kind == "cylinder":
            return '<cylinder radius="%g" length="%g"/>' % self.size
        if self.kind == "box":
            return '<box size="%g %g %g"/>' % self.size
        return '<sphere radius="%g"/>' % self.size[0]


def combined(prims):
    """Mass, centre of mass and diagonal inertia (about the COM, link axes) of primitives."""
    m = sum(p.mass for p in prims)
    com = [sum(p.mass * p.xyz[i] for p in prims) / m for i in range(3)]
    ixx = iyy = izz = 0.0
    for p in prims:
        a, b, c = p.inertia_link()
        dx, dy, dz = (p.xyz[i] - com[i] for i in range(3))
        ixx += a + p.mass * (dy * dy + dz * dz)
        iyy += b + p.mass * (dx * dx + dz * dz)
        izz += c + p.mass * (dx * dx + dy * dy)
    return m, com, (ixx, iyy, izz)


def xyz_text(v):
    return " ".join("%g" % round(x, 9) for x in v)


def link_xml(name, prims, mass_note, inertial=True):
    out = ['  <link name="%s">' % name]
    for p in prims:
        out.append("    <visual>")
        out.append('      <origin xyz="%s" rpy="%s"/>' % (xyz_text(p.xyz), p.rpy()))
        out.append("      <geometry>%s</geometry>" % p.geometry())
        out.append('      <material name="%s"/>' % p.material)
        out.append("    </visual>")
    for p in prims:
        out.append("    <collision>")
        out.append('      <origin xyz="%s" rpy="%s"/>' % (xyz_text(p.xyz), p.rpy()))
        out.append("      <geometry>%s</geometry>" % p.geometry())
        out.append("    </collision>")
    if inertial and prims:
        m, com, (ixx, iyy, izz) = combined(prims)
        out.append("    <!-- %s -->" % mass_note)
        out.append("    <inertial>")
        out.append('      <origin xyz="%s" rpy="0 0 0"/>' % xyz_text(com))
        out.append('      <mass value="%.6g"/>' % m)
        out.append(
            '      <inertia ixx="%.6g" ixy="0" ixz="0" iyy="%.6g" iyz="0" izz="%.6g"/>'
            % (ixx, iyy, izz))
        out.append("    </inertial>")
    out.append("  </link>")
    return "\n".join(out)


def joint_xml(name, parent, child, z, axis, limit_deg, vel, effort, note):
    out = ['  <!-- %s -->' % note]
    out.append('  <joint name="%s" type="revolute">' % name)
    out.append('    <parent link="%s"/>' % parent)
    out.append('    <child link="%s"/>' % child)
    out.append('    <origin xyz="0 0 %g" rpy="0 0 0"/>' % z)
    out.append('    <axis xyz="%s"/>' % axis)
    lim = math.radians(limit_deg)
    out.append('    <limit lower="%.6f" upper="%.6f" velocity="%.6g" effort="%g"/>'
               % (-lim, lim, vel, effort))
    out.append("  </joint>")
    return "\n".join(out)


def fixed_xml(name, parent, child, z):
    return "\n".join([
        '  <joint name="%s" type="fixed">' % name,
        '    <parent link="%s"/>' % parent,
        '    <child link="%s"/>' % child,
        '    <origin xyz="0 0 %g" rpy="0 0 0"/>' % z,
        "  </joint>"])


MATERIALS = """\
  <!-- Colours: nothing but the marker is white and nothing is red (the target ball is red),
       so marker and target detection stay unambiguous. -->
  <material name="arm"><color rgba="0.55 0.58 0.64 1"/></material>
  <material name="housing"><color rgba="0.22 0.30 0.52 1"/></material>
  <material name="tool"><color rgba="0.30 0.30 0.33 1"/></material>
  <material name="marker"><color rgba="1 1 1 1"/></material>"""

AL, POM = 2700.0, 1400.0  # kg/m^3
PLATE = Prim("box", (0.06, 0.06, 0.01), (0, 0, 0.005), mass=AL * 0.06 * 0.06 * 0.01,
             material="tool")
ROD = Prim("cylinder", (0.006, 0.10), (0, 0, 0.06), mass=AL * PI * 0.006 ** 2 * 0.10,
           material="tool")
MARKER = Prim("sphere", (0.012,), (0, 0, 0), mass=POM * 4 / 3 * PI * 0.012 ** 3,
              material="marker")


def tool_xml(flange_link):
    return "\n".join([
        "  <!-- tool plate and rod, fixed to the flange -->",
        fixed_xml("tool_mount", flange_link, "tool", 0),
        link_xml("tool", [PLATE, ROD], "plate + rod; mass from volume x 2700 kg/m3"),
        "  <!-- marker centre: plate 10 mm + rod 100 mm in front of the flange -->",
        fixed_xml("tip_mount", "tool", "tip", 0.11),
        link_xml("tip", [MARKER], "marker sphere; mass from volume x 1400 kg/m3"),
        "  <!-- the camera pair's mount frame: origin at the marker centre -->",
        fixed_xml("camera_mount_joint", "tip", "camera_mount", 0),
        '  <link name="camera_mount"/>'])


BASE = Prim("cylinder", (0.09, 0.20), (0, 0, 0.10), mass=3.04)
YOKE = lambda m: Prim("cylinder", (0.085, 0.07), (0, 0, 0.035), mass=m)
SHOULDER = lambda m: Prim("cylinder", (0.075, 0.16), along="y", mass=m, material="housing")
UPPER = lambda m: Prim("cylinder", (0.055, 0.31), (0, 0, 0.225), mass=m)
ELBOW = lambda m: Prim("cylinder", (0.065, 0.13), along="y", mass=m, material="housing")
WRIST = lambda m: Prim("cylinder", (0.05, 0.10), along="y", mass=m, material="housing")


def forearm(m, elbow_to_wrist):
    # from 60 mm above the elbow point to 60 mm below the wrist point
    h = elbow_to_wrist - 0.12
    return Prim("cylinder", (0.05, h), (0, 0, 0.06 + h / 2), mass=m)


def flange(m, wrist_to_flange):
    # a disc below the flange frame, from the wrist housing (50 mm) up to the flange
    h = wrist_to_flange - 0.05
    return Prim("cylinder", (0.04, h), (0, 0, -h / 2), mass=m)


def header(title, body):
    return '<?xml version="1.0"?>\n<!--\n  %s\n\n%s\n\n%s\n\n%s\n-->\n' % (
        title, body, SOURCES, TOOL)


def pa10_7c():
    parts = [header(
        "Mitsubishi PA-10-7C, primitive geometry, for calfree's bullet_pa10 backend.\n"
        "  Generated by gen_pa10_urdf.py: edit the tables there, not this file.",
        "  Zero pose: arm straight up along z; the shoulder (S2, S3), elbow (E1, E2) and wrist\n"
        "  (W1) axes each meet at a point [ORV, CHO, HRP, MBD]. Base frame at the floor.")]
    parts.append('<robot name="pa10_7c">')
    parts.append(MATERIALS)
    parts.append(link_xml("base_link", [BASE], "fixed base 3.04 kg [ORV, CHO]"))
    # name, parent, child, offset, axis, limit, velocity, effort, note, prims, mass note
    J = [
        ("S1", "base_link", "link1", 0.20, "0 0 1", 177, 1.0, 4.64 * 50,
         "S1: axis z; base to shoulder point 0.315 m = 0.20 (S1 at the base top) + 0.115 "
         "[ORV, CHO, MBD]; limit +-177 deg, 1 rad/s [ORV, CHO]",
         [YOKE(9.78)], "moved by S1: 9.78 kg [ORV, CHO]"),
        ("S2", "link1", "link2", 0.115, "0 1 0", 91, 1.0, 4.64 * 50,
         "S2: axis y at the shoulder point; limit +-91 deg (+-94 in some models), 1 rad/s "
         "[ORV, CHO, HRP]",
         [SHOULDER(8.41)], "moved by S2: 8.41 kg [ORV, CHO]"),
        ("S3", "link2", "link3", 0.0, "0 0 1", 174, 2.0, 2.0 * 50,
         "S3: axis z, offset 0; limit +-174 deg, 2 rad/s (1.5 in one model) [ORV, CHO]",
         [UPPER(3.51)], "moved by S3: 3.51 kg [ORV, CHO]"),
        ("E1", "link3", "link4", 0.45, "0 1 0", 137, 2.0, 2.0 * 50,
         "E1: axis y; shoulder to elbow 0.450 m; limit +-137 deg, 2 rad/s [ORV, CHO, MBD]",
         [ELBOW(4.31)], "moved by E1: 4.31 kg [ORV, CHO]"),
        ("E2", "link4", "link5", 0.0, "0 0 1", 255, 2 * PI, 0.29 * 50,
         "E2: axis z, offset 0; limit +-255 deg, 2 pi rad/s (2 in one model) [ORV, CHO]",
         [forearm(3.45, 0.50)], "moved by E2: 3.45 kg (4.01 in one model) [ORV, CHO]"),
        ("W1", "link5", "link6", 0.50, "0 1 0", 165, 2 * PI, 0.29 * 50,
         "W1: axis y; elbow to wrist 0.500 m; limit +-165 deg, 2 pi rad/s (or 2) "
         "[ORV, CHO, MBD]",
         [WRIST(1.46)], "moved by W1: 1.46 kg [ORV, CHO]"),
        ("W2", "link6", "link7", 0.08, "0 0 1", 255, 2 * PI, 0.29 * 50,
         "W2: axis z; wrist to flange 0.080 m; limit +-255 deg, 2 pi rad/s (or 2) "
         "[ORV, CHO, MBD]. Frame link7 is the flange.",
         [flange(0.24, 0.08)], "moved by W2: 0.24 kg [ORV, CHO]"),
    ]
    for name, parent, child, z, axis, lim, vel, eff, note, prims, mnote in J:
        parts.append(joint_xml(name, parent, child, z, axis, lim, vel, eff, note))
        parts.append(link_xml(child, prims, mnote))
    parts.append(tool_xml("link7"))
    parts.append("</robot>\n")
    return "\n".join(parts)


def pa10_6c():
    parts = [header(
        "Mitsubishi PA-10-6C, primitive geometry, for calfree's bullet_pa10 backend.\n"
        "  Generated by gen_pa10_urdf.py: edit the tables there, not this file.",
        "  Six joints S1, S2, E1, E2, W1, W2; zero pose straight up along z. Lengths\n"
        "  0.317 / 0.450 / 0.480 / 0.070 m and limits +-177, +-91, +-137, +-255, +-165, +-360 deg\n"
        "  [LAAS]. Velocity limits and masses are not in [LAAS]: they are the PA-10-7C's values\n"
        "  of the corresponding joints and links [ORV, CHO] (an assumption); link2 carries the\n"
        "  7C's shoulder housing and upper arm (8.41 + 3.51 kg), as the 6C has no S3.")]
    parts.append('<robot name="pa10_6c">')
    parts.append(MATERIALS)
    parts.append(link_xml("base_link", [BASE], "fixed base 3.04 kg (7C value) [ORV, CHO]"))
    J = [
        ("S1", "base_link", "link1", 0.20, "0 0 1", 177, 1.0, 4.64 * 50,
         "S1: axis z; base to shoulder point 0.317 m = 0.20 + 0.117 [LAAS]; +-177 deg [LAAS]; "
         "1 rad/s (7C) [ORV]",
         [YOKE(9.78)], "9.78 kg (7C link1) [ORV, CHO]"),
        ("S2", "link1", "link2", 0.117, "0 1 0", 91, 1.0, 4.64 * 50,
         "S2: axis y at the shoulder point; +-91 deg [LAAS]; 1 rad/s (7C) [ORV]",
         [SHOULDER(8.41), UPPER(3.51)], "8.41 + 3.51 kg (7C link2 + link3) [ORV, CHO]"),
        ("E1", "link2", "link3", 0.45, "0 1 0", 137, 2.0, 2.0 * 50,
         "E1: axis y; shoulder to elbow 0.450 m; +-137 deg [LAAS]; 2 rad/s (7C) [ORV]",
         [ELBOW(4.31)], "4.31 kg (7C link4) [ORV, CHO]"),
        ("E2", "link3", "link4", 0.0, "0 0 1", 255, 2 * PI, 0.29 * 50,
         "E2: axis z, offset 0; +-255 deg [LAAS]; 2 pi rad/s (7C) [ORV]",
         [forearm(3.45, 0.48)], "3.45 kg (7C link5) [ORV, CHO]"),
        ("W1", "link4", "link5", 0.48, "0 1 0", 165, 2 * PI, 0.29 * 50,
         "W1: axis y; elbow to wrist 0.480 m; +-165 deg [LAAS]; 2 pi rad/s (7C) [ORV]",
         [WRIST(1.46)], "1.46 kg (7C link6) [ORV, CHO]"),
        ("W2", "link5", "link6", 0.07, "0 0 1", 360, 2 * PI, 0.29 * 50,
         "W2: axis z; wrist to flange 0.070 m; +-360 deg [LAAS]; 2 pi rad/s (7C) [ORV]. "
         "Frame link6 is the flange.",
         [flange(0.24, 0.07)], "0.24 kg (7C link7) [ORV, CHO]"),
    ]
    for name, parent, child, z, axis, lim, vel, eff, note, prims, mnote in J:
        parts.append(joint_xml(name, parent, child, z, axis, lim, vel, eff, note))
        parts.append(link_xml(child, prims, mnote))
    parts.append(tool_xml("link6"))
    parts.append("</robot>\n")
    return "\n".join(parts)


if __name__ == "__main__":
    here = os.path.dirname(os.path.abspath(__file__))
    for name, text in (("pa10_7c.urdf", pa10_7c()), ("pa10_6c.urdf", pa10_6c())):
        with open(os.path.join(here, name), "w") as f:
            f.write(text)
        print("wrote", name)
