<?xml version="1.0"?>
<!-- The seed paper's 8-joint redundant arm (docs/seed-arm.md) as MJCF, for the
     simulator in sim/ (docs/sim.md). Written for rtik (Apache-2.0, as the project).

     Units: SI. One length unit of the seed arm is taken as 1 cm, so each link is
     0.14 m and the arm 0.56 m long; MuJoCo's tip position times 100 is rtik's
     (sim/tests/test_models.py checks docs/seed-arm.md's FK vectors). Joint angles
     are the same numbers in both.

     Geometry: the elementary chain Rz(q1) Rx(q2) Tz(14) ... Rz(q7) Rx(q8) Tz(14)
     of Model::seed_arm: each module is a "cone" body (hinge about its z) and a
     "sphere" body (hinge about its x) at the same point, then 0.14 m along z to the
     next module; no joint offsets; limits +-180 deg (cone) and +-120 deg (sphere)
     as rtik's; the site "tip" is the end of the fourth link. No collisions
     (contype 0): the arm moves in free space, as the controller assumes.

     Masses and inertias (stated here; the geoms are massless and only drawn):
       - each link (the sphere body): a solid cylinder, m = 1 kg, radius 0.025 m,
         length 0.14 m, centre of mass at its middle (0.07 m along z):
         Ixx = Iyy = m (3 r^2 + L^2) / 12 = 0.00178958, Izz = m r^2 / 2 = 0.0003125 kg m^2;
       - each cone body: the motor of the module, a solid sphere m = 0.3 kg,
         radius 0.03 m at the joint: I = 2/5 m r^2 = 0.000108 kg m^2.
       The arm weighs 5.2 kg. Per joint: armature 0.01 kg m^2 (a geared motor's
       reflected rotor inertia), damping 0.1 N m s/rad (gear friction).

     Torque limits (actuatorfrcrange, N m): the gravity torque of the stretched arm
     held horizontal, about doubled: sphere1 needs 13.5 N m (limit 30), sphere2
     7.4 (16), sphere3 3.2 (8), sphere4 0.7 (4); each cone joint has its sphere
     joint's limit. The limit bounds the sum of both actuators and the gravity
     compensation (actuatorgravcomp: the motor carries the arm's weight, as a real
     robot's driver does; bodies have gravcomp 1).

     Actuators: per joint a position actuator (kp = 60 x the torque limit, N m/rad:
     full torque at 1/60 rad = 0.95 deg of error) and a velocity actuator
     (kv = 2 sqrt(kp M_ii), M_ii the joint's diagonal of the mass matrix with
     armature at the ready posture: critical damping there). The simulator sets
     their targets to the command's q and qdot, and a motor actuator (torque = ctrl)
     to the inertia feed-forward M(q) qddot of the command's qddot (docs/sim.md). -->
<mujoco model="seed-arm">
    <compiler angle="radian" autolimits="true"/>
    <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81"/>
    <default>
        <joint armature="0.01" damping="0.1" actuatorgravcomp="true"/>
        <geom contype="0" conaffinity="0" rgba="0.7 0.7 0.75 1"/>
    </default>
    <worldbody>
        <body gravcomp="1" name="cone1_link" pos="0 0 0">
            <inertial pos="0 0 0" mass="0.3" diaginertia="0.000108 0.000108 0.000108"/>
            <joint name="cone1" axis="0 0 1" range="-3.141592653589793 3.141592653589793" actuatorfrcrange="-30 30"/>
            <geom type="sphere" size="0.03" mass="0"/>
            <body gravcomp="1" name="sphere1_link">
                <inertial pos="0 0 0.07" mass="1.0" diaginertia="0.00178958 0.00178958 0.0003125"/>
                <joint name="sphere1" axis="1 0 0" range="-2.0943951023931953 2.0943951023931953" actuatorfrcrange="-30 30"/>
                <geom type="capsule" fromto="0 0 0 0 0 0.14" size="0.025" mass="0"/>
                <body gravcomp="1" name="cone2_link" pos="0 0 0.14">
                    <inertial pos="0 0 0" mass="0.3" diaginertia="0.000108 0.000108 0.000108"/>
                    <joint name="cone2" axis="0 0 1" range="-3.141592653589793 3.141592653589793" actuatorfrcrange="-16 16"/>
                    <geom type="sphere" size="0.03" mass="0"/>
                    <body gravcomp="1" name="sphere2_link">
                        <inertial pos="0 0 0.07" mass="1.0" diaginertia="0.00178958 0.00178958 0.0003125"/>
                        <joint name="sphere2" axis="1 0 0" range="-2.0943951023931953 2.0943951023931953" actuatorfrcrange="-16 16"/>
                        <geom type="capsule" fromto="0 0 0 0 0 0.14" size="0.025" mass="0"/>
                        <body gravcomp="1" name="cone3_link" pos="0 0 0.14">
                            <inertial pos="0 0 0" mass="0.3" diaginertia="0.000108 0.000108 0.000108"/>
                            <joint name="cone3" axis="0 0 1" range="-3.141592653589793 3.141592653589793" actuatorfrcrange="-8 8"/>
                            <geom type="sphere" size="0.03" mass="0"/>
                            <body gravcomp="1" name="sphere3_link">
                                <inertial pos="0 0 0.07" mass="1.0" diaginertia="0.00178958 0.00178958 0.0003125"/>
                                <joint name="sphere3" axis="1 0 0" range="-2.0943951023931953 2.0943951023931953" actuatorfrcrange="-8 8"/>
                                <geom type="capsule" fromto="0 0 0 0 0 0.14" size="0.025" mass="0"/>
                                <body gravcomp="1" name="cone4_link" pos="0 0 0.14">
                                    <inertial pos="0 0 0" mass="0.3" diaginertia="0.000108 0.000108 0.000108"/>
                                    <joint name="cone4" axis="0 0 1" range="-3.141592653589793 3.141592653589793" actuatorfrcrange="-4 4"/>
                                    <geom type="sphere" size="0.03" mass="0"/>
                                    <body gravcomp="1" name="sphere4_link">
                                        <inertial pos="0 0 0.07" mass="1.0" diaginertia="0.00178958 0.00178958 0.0003125"/>
                                        <joint name="sphere4" axis="1 0 0" range="-2.0943951023931953 2.0943951023931953" actuatorfrcrange="-4 4"/>
                                        <geom type="capsule" fromto="0 0 0 0 0 0.14" size="0.025" mass="0"/>
                                        <site name="tip" pos="0 0 0.14" size="0.005"/>
                                    </body>
                                </body>
                            </body>
                        </body>
                    </body>
                </body>
            </body>
        </body>
    </worldbody>
    <actuator>
        <position name="cone1_kp" joint="cone1" kp="1800"/>
        <position name="sphere1_kp" joint="sphere1" kp="1800"/>
        <position name="cone2_kp" joint="cone2" kp="960"/>
        <position name="sphere2_kp" joint="sphere2" kp="960"/>
        <position name="cone3_kp" joint="cone3" kp="480"/>
        <position name="sphere3_kp" joint="sphere3" kp="480"/>
        <position name="cone4_kp" joint="cone4" kp="240"/>
        <position name="sphere4_kp" joint="sphere4" kp="240"/>
        <velocity name="cone1_kv" joint="cone1" kv="46.6"/>
        <velocity name="sphere1_kv" joint="sphere1" kv="54.9"/>
        <velocity name="cone2_kv" joint="cone2" kv="20.8"/>
        <velocity name="sphere2_kv" joint="sphere2" kv="27.3"/>
        <velocity name="cone3_kv" joint="cone3" kv="7.85"/>
        <velocity name="sphere3_kv" joint="sphere3" kv="11.3"/>
        <velocity name="cone4_kv" joint="cone4" kv="3.4"/>
        <velocity name="sphere4_kv" joint="sphere4" kv="4"/>
        <motor name="cone1_ff" joint="cone1" gear="1"/>
        <motor name="sphere1_ff" joint="sphere1" gear="1"/>
        <motor name="cone2_ff" joint="cone2" gear="1"/>
        <motor name="sphere2_ff" joint="sphere2" gear="1"/>
        <motor name="cone3_ff" joint="cone3" gear="1"/>
        <motor name="sphere3_ff" joint="sphere3" gear="1"/>
        <motor name="cone4_ff" joint="cone4" gear="1"/>
        <motor name="sphere4_ff" joint="sphere4" gear="1"/>
    </actuator>
    <keyframe>
        <!-- rtik's "ready" posture: every sphere joint at 30 deg -->
        <key name="ready" qpos="0 0.5235987755982988 0 0.5235987755982988 0 0.5235987755982988 0 0.5235987755982988"/>
    </keyframe>
</mujoco>
