//! The commented rig files `frictionlab init` writes, one per rig kind
//! ([`super::rig::RigFileKind::template`]).

pub(super) const TWO_DOF: &str = r#"# A two-dof friction rig: a block (mass m) on a belt moving at the belt
# speed, held by spring k1, pressed by an angle body (inertia J, lever arm
# r, springs k2 and k3) whose rotation changes the normal force.
# Every key is in docs/rig-file.md; `frictionlab params --rig rig.toml`
# prints the nondimensional parameters these values give. The values
# here are the seed paper's Fig. 19 rig: replace them with yours.
[rig]
kind = "two-dof"
block_mass_kg = 0.40
angle_inertia_kg_m2 = 3.85e-4
lever_arm_m = 0.05             # r, with y = r·φ
k1_n_per_m = 374.0
k2_n_per_m = 200.0
k3_n_per_m = 294.0
c1_n_s_per_m = 0.0
c2_n_s_per_m = 0.0
normal_force_n = 3.3           # N0
mu0 = 1.1
belt_speed_m_per_s = 0.0333    # signed; run.toml may give one per recording

# Each sensor: volts = volts_per_unit·quantity + offset_volts, the column
# named as the recording names it (`frictionlab inspect FILE` lists them).
[channels.displacement]        # the block's position, V per metre
column = "Laser"
volts_per_unit = 200.0
offset_volts = 5.0
range_volts = [0.0, 10.0]      # readings outside are refused (or --clip)

[channels.angle]               # the angle body's rotation, V per radian
column = "Hall"
volts_per_unit = 20.0
offset_volts = 2.5

[conditioning]
filter = { kind = "elliptic", order = "auto", cutoff_hz = "auto" }
differentiator = { kind = "central" }
"#;

pub(super) const BLOCK_ONLY: &str = r#"# A block-only friction rig: a block (mass m) on a spring k1 over a
# surface moving at the belt speed, pressed by a constant normal force.
# Every key is in docs/rig-file.md; `frictionlab params --rig rig.toml`
# prints the scales these values give. Replace the values with yours.
[rig]
kind = "block-only"
block_mass_kg = 0.40
k1_n_per_m = 374.0
normal_force_n = 3.3
mu0 = 1.1                      # sets the force scale only
belt_speed_m_per_s = 0.0333    # signed; run.toml may give one per recording

# volts = volts_per_unit·metres + offset_volts; a force sensor on the
# spring reads k1·x instead: volts_per_unit is then its gain times k1
# (negative when the force is positive for x < 0), see docs/rig-file.md.
[channels.displacement]
column = "Laser"
volts_per_unit = 200.0
offset_volts = 5.0

[conditioning]
despike = { kind = "hampel", window = 21, threshold = 4.0 }
filter = { kind = "elliptic", order = "auto", cutoff_hz = "auto" }
differentiator = { kind = "central" }
"#;

pub(super) const DRIVEN: &str = r#"# A driven rig: a body moved along a guide by a measured drive force
# (a linear axis, a robot joint, a force-sensor tribometer):
# m·a = F + offset + T(v_rel). Every key is in docs/rig-file.md
# ("Driven rigs"). Replace the values with yours.
[rig]
kind = "driven"
# block_mass_kg = 95.0         # leave out to identify the mass
belt_speed_m_per_s = 0.0       # the guide's speed (0: a fixed guide)
# normal_force_n = 10.0        # only to fit F/N (--coefficient)

[channels.displacement]        # volts = volts_per_unit·metres + offset_volts
column = "position_m"
volts_per_unit = 1.0

[channels.force]               # volts = volts_per_unit·newtons + offset_volts
column = "force_v"
volts_per_unit = 0.01
"#;

pub(super) const TRIBOMETER: &str = r#"# A tribometer: the position of the moving body and the friction force
# measured directly (a force sensor on the contact), with the normal force
# measured or given. Every key is in docs/rig-file.md ("Tribometers").
# Replace the values with yours.
[rig]
kind = "tribometer"
# normal_force_n = 4.8         # a constant normal force, or [channels.normal]

[channels.displacement]        # volts = volts_per_unit·metres + offset_volts
column = "position_m"
volts_per_unit = 1.0

[channels.friction]            # volts = volts_per_unit·newtons + offset_volts
column = "friction_n"
volts_per_unit = 1.0           # negative when the sensor is signed against the motion

# [channels.normal]            # the coefficient F/N sample by sample
# column = "normal_n"
# volts_per_unit = 1.0
"#;
