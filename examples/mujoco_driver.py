#!/usr/bin/env python3
"""JVRC-1 simulated in MuJoCo, driven by Strata through the robot protocol.

A plant Strata did not write: this driver builds a MuJoCo model from the
same URDF the controller reads (`robots/<id>/<id>.urdf`), with the feet from
the soles of `robots/<id>/collision.json`, and speaks the robot protocol of
the `strata-schemas` crate docs, exactly as a hardware bridge would:

- every control period it publishes a `RobotStateMsg` (JSON) on
  `strata/<robot>/state`: `q = [base position, base quaternion x y z w,
  joints]`, `v = [base linear velocity, base angular velocity (both in the
  BASE frame), joint rates]`, joints in the controller's DoF order (the
  URDF's depth-first walk, children in file order), one
  `contact_forces` wrench per sole (the wrench of the floor on the robot,
  world axes, at the sole centre, force then torque), the `dof_names`
  (which the controller checks against its model) and `stamp` = MuJoCo
  time;
- with `--hardware-like` it publishes instead what hardware measures, never
  the base (for `strata controller --estimate-base`): `q` and `v` of the
  joints alone, `imu` from MuJoCo's `gyro` and `accelerometer` on a site at
  the base link's origin in its axes (angular velocity; specific force,
  +9.81 up at rest), and each sole's wrench in the sole link's own axes
  (`"axes": "sensor"`: the floor's wrench on the foot at the sole centre,
  as a force-torque sensor fixed to the foot measures it), with optional
  seeded errors (`--encoder-noise`, `--rate-noise`, `--gyro-noise`,
  `--gyro-bias`, `--accel-noise`, `--force-noise`, `--seed`;
  `--no-joint-rates`); `--truth FILE` keeps MuJoCo's base (the ground
  truth) at every stamp published;
- it applies the torques of the newest `CommandMsg` on
  `strata/<robot>/command` (`"mode":"torque"`) until the next one;
- it holds safely on its own: before the first command, on
  `"mode":"damping"`, and when no command has come for `--command-timeout`
  (or the newest answers a state older than that), it switches to a joint
  PD around the posture it had when the hold began, on top of a
  contact-consistent gravity compensation (gains `--hold-kp`, `--hold-kd`,
  capped per joint by what an explicit PD keeps stable on that joint's
  inertia; see `Hold`).

Usage (the controller listens on tcp/127.0.0.1:7447 by default):

    python3 -m venv ~/.cache/strata/venv-mujoco
    ~/.cache/strata/venv-mujoco/bin/pip install -r examples/requirements-mujoco.txt
    strata controller --robot jvrc1 --backend external --behaviour stand
    ~/.cache/strata/venv-mujoco/bin/python examples/mujoco_driver.py --seconds 30

## Starting point for a real robot's bridge

Replace three functions and keep the rest (argument parsing, the Zenoh
session, the message shapes, the hold and its timeout):
`Plant.read_hardware()` returns the measured joints, the IMU, the sole
wrenches in the sensors' axes and a monotonic stamp (on hardware: encoders,
the IMU, the foot force-torque sensors; run the controller with
`--estimate-base`; `Plant.read()` instead if the robot has its own base
estimate),
`Plant.apply(tau)` writes joint torques to the amplifiers, and
`Plant.advance()` waits for the next control period (a hardware clock
instead of `mj_step`). Keep the hold on the robot side: it is what keeps
the robot safe when the network or the controller goes away.

## Pacing (`--pace`)

- `realtime` (default): one control period of MuJoCo per period of wall
  time; the command applied is the newest received, whatever state it
  answered (a real robot's situation: 1-2 periods of delay at 1 kHz over
  loopback).
- `lockstep`: after publishing a state, wait until the command answering
  that stamp arrives (at most `--lockstep-timeout` seconds of wall time,
  then the step is taken under the hold and counted), then step. Simulated
  time then advances only as fast as the controller answers, so a slow debug
  build on a loaded machine still sees the plant it would see at full
  speed: every command is applied to the state it was computed from (zero
  delay, as in Strata's own simulator). The controller itself stays
  real-time paced (its External backend takes the newest state each cycle
  and answers it once): its 20 ms state watchdog is not reached as long
  as one step (MuJoCo plus two JSON messages) takes less.
- `fast`: no waiting at all (for the naive-model experiments, without a
  controller).

## What makes the MuJoCo model a faithful, stable plant (`--model faithful`)

Built as a new user would (`--model naive`: the URDF's links and joints,
box feet, MuJoCo's defaults: no armature, no joint damping, Euler, default
contacts), JVRC-1 is numerically unstable in MuJoCo even under a plain
joint PD. Each choice below, and why:

1. Armature (reflected rotor inertia) on every joint. The finger links
   weigh 0.2 kg with inertias of 1e-5 kg m^2 about their axes (and the
   wrist and neck links are light too): with a 1 ms step, an explicit
   joint PD with any useful damping has `Kd dt / I >> 2` there and blows
   up (measured: diverged within 0.4 s at 300 N m/rad, 10 N m s/rad, and
   at 50, 0.05; the controller's torques, which scale with the model's
   own inertia, did keep the naive model standing for 3 s and through the
   push, but every step of the driver's hold then endangers it; with the
   armature alone the PD hold no longer diverges). A real actuator adds its rotor inertia times the
   gear ratio squared (0.01-1 kg m^2 for humanoid joints, far above those
   link inertias), which MuJoCo models as `armature` on the joint's
   diagonal of the mass matrix. Chosen small, so that the plant stays close
   to the rigid-body model the controller has (which has no armature):
   `ARMATURE` below, 0.02 kg m^2 for the legs and waist, 0.01 for arms and
   neck, 0.002 for wrists and fingers.
2. Joint damping (viscous friction of the gearbox), `DAMPING` below
   (0.2 N m s/rad for legs and waist, 0.1 for arms and neck, 0.02 for
   wrists and fingers): a real actuator has it, and MuJoCo integrates it
   implicitly with the `implicitfast` integrator, so it damps the light
   links' fast modes at no stability cost. Small against the controller's
   own damping (tens of N m s/rad through the tasks).
3. `implicitfast` integrator (MuJoCo's recommended one): joint damping and
   the contact's velocity-dependent forces are integrated implicitly.
4. Time step 1 ms, the control period (the controller's state rate):
   torques are held for one step, as the controller assumes.
5. Feet: four small spheres at each sole's corners (`collision.json`
   `corners`), not a box. Strata's controller places the support forces
   at the sole corners and its own simulator has point contacts there;
   MuJoCo's box-plane contact also gives up to four points, but they move
   among the corners and edges as the box rocks (measured under the hold,
   everything else faithful: the base crept 19 mm in 5 s on box feet,
   0.04 mm on the spheres). Radius 5 mm, centres 5 mm above the sole plane, so
   the contact points lie in the sole plane.
6. Contacts: MuJoCo's own soft contacts, elliptic friction cones,
   friction 0.8 (the floor of Strata's simulator; the behaviours assume
   0.6), `solref` time constant 5 ms (stiffer than the default 20 ms,
   under which the base sank 0.9 mm in 5 s of hold and the push slipped
   the feet 0.27 mm instead of 0.06; 5 ms stays above MuJoCo's floor of
   two time steps),
   `solimp` 0.95-0.99 over 1 mm, `noslip_iterations` 0 (no hidden rigid
   contact: the slip measured is MuJoCo's own).
7. Only the soles collide (with the floor). The URDF's collision meshes are
   not read (neither does Strata: it has `collision.json`'s capsules,
   which it avoids by control, not by contact).
8. Mimic joints (the fingers) are independent joints, as in the
   controller's model.

Links without `<inertial>` (sensor frames) are massless bodies welded to
their parent, as in the URDF. The free joint is on the URDF root
(`base_link`, massless, welded to the pelvis at the same origin).
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import os
import sys
import threading
import time
import xml.etree.ElementTree as ET

import mujoco
import numpy as np

# Armature (kg m^2) and damping (N m s/rad) per joint, by name prefix;
# see the module docs (choices 1 and 2).
ARMATURE = [
    (("L_UTHUMB", "L_LTHUMB", "L_UINDEX", "L_LINDEX", "L_ULITTLE", "L_LLITTLE",
      "R_UTHUMB", "R_LTHUMB", "R_UINDEX", "R_LINDEX", "R_ULITTLE", "R_LLITTLE",
      "L_WRIST", "R_WRIST"), 0.002),
    (("L_SHOULDER", "R_SHOULDER", "L_ELBOW", "R_ELBOW", "NECK"), 0.01),
    (("L_HIP", "R_HIP", "L_KNEE", "R_KNEE", "L_ANKLE", "R_ANKLE", "WAIST"), 0.02),
]
DAMPING = [
    (ARMATURE[0][0], 0.02),
    (ARMATURE[1][0], 0.1),
    (ARMATURE[2][0], 0.2),
]
SPHERE_RADIUS = 0.005
# The faithful model's contact and actuator settings (choices 1, 2 and 6 of
# the module docs); `--armature-scale` etc. vary them for experiments.
TUNE = {"armature_scale": 1.0, "damping_scale": 1.0, "friction": 0.8, "contact_time": 0.005}


def per_joint(table, name, default=0.0):
    for prefixes, value in table:
        if name.startswith(prefixes):
            return value
    return default


def rpy_to_quat(rpy):
    """URDF rpy (fixed axes x, y, z) to a MuJoCo quaternion (w x y z)."""
    r, p, y = rpy
    cr, sr = math.cos(r / 2), math.sin(r / 2)
    cp, sp = math.cos(p / 2), math.sin(p / 2)
    cy, sy = math.cos(y / 2), math.sin(y / 2)
    return [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]


def rpy_to_matrix(rpy):
    q = np.array(rpy_to_quat(rpy))
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, q)
    return m.reshape(3, 3)


def floats(text, default="0 0 0"):
    return [float(x) for x in (text or default).split()]


def fmt(values):
    return " ".join(f"{v:.10g}" for v in values)


class Urdf:
    """The links, joints and tree of a URDF (what a MuJoCo body tree needs)."""

    def __init__(self, path):
        root = ET.parse(path).getroot()
        self.links = {l.get("name"): l for l in root.findall("link")}
        self.joints = root.findall("joint")
        self.children = {name: [] for name in self.links}
        parents = set()
        for j in self.joints:
            self.children[j.find("parent").get("link")].append(j)
            parents.add(j.find("child").get("link"))
        roots = [n for n in self.links if n not in parents]
        if len(roots) != 1:
            raise SystemExit(f"{path}: {len(roots)} root links, expected one")
        self.root = roots[0]
        # The controller's order (strata-model's): depth-first, the children
        # of a link in the order their joints appear in the file (not
        # Pinocchio's joint-name order: the controller refuses a state whose
        # `dof_names` differ, which is how this was found). MuJoCo numbers
        # DoFs in the order of the bodies in the MJCF, so the bodies are
        # written in this order.

    def actuated(self):
        """Names of the moving joints, depth-first, children in file order."""
        out = []

        def walk(link):
            for j in self.children[link]:
                if j.get("type") in ("revolute", "continuous", "prismatic"):
                    out.append(j.get("name"))
                walk(j.find("child").get("link"))

        walk(self.root)
        return out


def inertial_xml(link):
    inertial = link.find("inertial")
    if inertial is None:
        return ""
    mass = float(inertial.find("mass").get("value"))
    origin = inertial.find("origin")
    xyz = floats(origin.get("xyz") if origin is not None else None)
    rpy = floats(origin.get("rpy") if origin is not None else None)
    i = inertial.find("inertia")
    ixx, iyy, izz, ixy, ixz, iyz = (float(i.get(k, 0)) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"))
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    rot = rpy_to_matrix(rpy)
    inertia = rot @ inertia @ rot.T  # into the link frame
    full = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]
    return f'<inertial pos="{fmt(xyz)}" mass="{mass:.10g}" fullinertia="{fmt(full)}"/>'


def sole_geoms(sole, naive):
    """The contact geometry of one sole (collision.json), in its link frame."""
    name = sole["name"]
    normal = np.array(sole["normal"], dtype=float)
    if naive:
        # As a new user would: a thin box whose bottom face is the sole.
        half = 0.01
        centre = np.array(sole["center"]) - half * normal
        hx, hy = sole["half_extents"]
        return [f'<geom name="{name}" class="sole" type="box" size="{fmt([hx, hy, half])}" pos="{fmt(centre)}"/>']
    out = []
    for k, corner in enumerate(sole["corners"]):
        centre = np.array(corner) + SPHERE_RADIUS * normal
        out.append(
            f'<geom name="{name}_{k}" class="sole" type="sphere" size="{SPHERE_RADIUS}" pos="{fmt(centre)}"/>'
        )
    return out


def build_mjcf(urdf, collision, naive, timestep, tune):
    soles_by_link = {}
    for s in collision["soles"]:
        soles_by_link.setdefault(s["link"], []).append(s)
    body_lines = []

    def body(link_name, joint, depth):
        pad = "  " * depth
        link = urdf.links[link_name]
        if joint is None:
            pos, quat = [0, 0, 0], [1, 0, 0, 0]
        else:
            origin = joint.find("origin")
            pos = floats(origin.get("xyz") if origin is not None else None)
            quat = rpy_to_quat(floats(origin.get("rpy") if origin is not None else None))
        body_lines.append(f'{pad}<body name="{link_name}" pos="{fmt(pos)}" quat="{fmt(quat)}">')
        if joint is None:
            body_lines.append(f'{pad}  <freejoint name="root"/>')
            # The IMU (`--hardware-like`): at the base link's origin, in its
            # axes, as the robot protocol's `imu` is defined.
            body_lines.append(f'{pad}  <site name="imu" pos="0 0 0" quat="1 0 0 0"/>')
        elif joint.get("type") in ("revolute", "continuous", "prismatic"):
            name = joint.get("name")
            axis = floats(joint.find("axis").get("xyz") if joint.find("axis") is not None else "1 0 0")
            kind = "slide" if joint.get("type") == "prismatic" else "hinge"
            attrs = [f'name="{name}"', f'type="{kind}"', f'axis="{fmt(axis)}"']
            limit = joint.find("limit")
            if joint.get("type") != "continuous" and limit is not None and limit.get("lower") is not None:
                attrs.append(f'range="{limit.get("lower")} {limit.get("upper")}" limited="true"')
            if not naive:
                arm = per_joint(ARMATURE, name) * tune["armature_scale"]
                attrs.append(f'armature="{arm:.6g}" damping="{per_joint(DAMPING, name) * tune["damping_scale"]:.6g}"')
            body_lines.append(f'{pad}  <joint {" ".join(attrs)}/>')
        inertial = inertial_xml(link)
        if inertial:
            body_lines.append(f"{pad}  {inertial}")
        for s in soles_by_link.get(link_name, []):
            for g in sole_geoms(s, naive):
                body_lines.append(f"{pad}  {g}")
        for j in urdf.children[link_name]:
            body(j.find("child").get("link"), j, depth + 1)
        body_lines.append(f"{pad}</body>")

    body(urdf.root, None, 2)
    motors = []
    for name in urdf.actuated():
        j = next(j for j in urdf.joints if j.get("name") == name)
        limit = j.find("limit")
        effort = float(limit.get("effort")) if limit is not None and limit.get("effort") else 0.0
        rng = f' ctrlrange="{-effort} {effort}" ctrllimited="true"' if effort > 0 else ""
        motors.append(f'    <motor name="{name}" joint="{name}"{rng}/>')
    contact = (
        f' friction="{tune["friction"]} 0.005 0.0001" solref="{tune["contact_time"]} 1" '
        f'solimp="0.95 0.99 0.001"'
    )
    if naive:
        option = f'<option timestep="{timestep}"/>'
        sole_default = '<default class="sole"><geom contype="1" conaffinity="1"/></default>'
    else:
        option = (
            f'<option timestep="{timestep}" integrator="implicitfast" cone="elliptic" '
            f'noslip_iterations="0"/>'
        )
        sole_default = (
            '<default class="sole"><geom contype="1" conaffinity="1" condim="3"'
            f'{contact}/></default>'
        )
    return "\n".join(
        [
            f'<mujoco model="{collision["robot"]}">',
            '  <compiler angle="radian" inertiafromgeom="false" balanceinertia="false"/>',
            f"  {option}",
            "  <default>",
            '    <geom contype="0" conaffinity="0"/>',
            f"    {sole_default}",
            "  </default>",
            "  <worldbody>",
            '    <geom name="floor" type="plane" size="0 0 1" contype="1" conaffinity="1"'
            + ("" if naive else f' condim="3"{contact}')
            + "/>",
            *body_lines,
            "  </worldbody>",
            "  <actuator>",
            *motors,
            "  </actuator>",
            "  <sensor>",
            '    <gyro name="imu_gyro" site="imu"/>',
            '    <accelerometer name="imu_accelerometer" site="imu"/>',
            "  </sensor>",
            "</mujoco>",
        ]
    )


class Plant:
    """The MuJoCo model and data, read and written in the robot protocol's terms."""

    def __init__(self, robot_dir, robot, naive, timestep, tune=None):
        tune = {**TUNE, **(tune or {})}
        urdf = Urdf(os.path.join(robot_dir, f"{robot}.urdf"))
        with open(os.path.join(robot_dir, "collision.json")) as f:
            self.collision = json.load(f)
        self.xml = build_mjcf(urdf, self.collision, naive, timestep, tune)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        self.joints = urdf.actuated()
        self.dof_names = ["base_x", "base_y", "base_z", "base_rx", "base_ry", "base_rz"] + self.joints
        m = self.model
        self.qadr = np.array([m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in self.joints])
        self.vadr = np.array([m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in self.joints])
        self.act = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in self.joints])
        self.effort = np.array([m.actuator_ctrlrange[a, 1] for a in self.act])
        self.root = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, urdf.root)
        self.floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        # Sole geoms -> (sole index), and each sole's link and centre.
        self.soles = []
        self.geom_sole = {}
        for k, s in enumerate(self.collision["soles"]):
            body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, s["link"])
            self.soles.append((s["name"], body, np.array(s["center"], dtype=float)))
            for g in range(m.ngeom):
                if m.geom_bodyid[g] == body and m.geom_contype[g]:
                    self.geom_sole[g] = k
        self.tau = np.zeros(len(self.joints))
        self.gyro = m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "imu_gyro")]
        self.accelerometer = m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "imu_accelerometer")]
        hand = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "r_wrist")
        self.hand = hand if hand >= 0 else None

    def stand(self):
        """The collision model's standing posture, soles on the floor."""
        d = self.data
        mujoco.mj_resetData(self.model, d)
        posture = self.collision.get("standing_posture", {})
        for n, a in zip(self.joints, self.qadr):
            d.qpos[a] = posture.get(n, 0.0)
        d.qpos[0:3] = [0, 0, 1.0]
        d.qpos[3:7] = [1, 0, 0, 0]
        mujoco.mj_kinematics(self.model, d)
        lowest = min(
            (d.xpos[b] + d.xmat[b].reshape(3, 3) @ np.array(c))[2]
            for s in self.collision["soles"]
            for b in [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, s["link"])]
            for c in s["corners"]
        )
        d.qpos[2] -= lowest
        mujoco.mj_forward(self.model, d)

    def read(self):
        """(stamp, q, v, contact_forces) in the robot protocol's conventions."""
        d = self.data
        w, x, y, z = d.qpos[3:7]
        rot = d.xmat[self.root].reshape(3, 3)
        q = [*d.qpos[0:3], x, y, z, w, *d.qpos[self.qadr]]
        # MuJoCo's free joint: linear velocity in world axes, angular in the body frame.
        v_lin = rot.T @ d.qvel[0:3]
        v = [*v_lin, *d.qvel[3:6], *d.qvel[self.vadr]]
        return d.time, q, v, self.sole_wrenches()

    def read_hardware(self, noise):
        """(stamp, q, v, imu, contact_forces) as hardware measures them
        (`--hardware-like`): the joints alone, the IMU at the base link's
        origin in its axes (MuJoCo's gyro and accelerometer), each sole's
        wrench in the sole link's own axes; never the base.

        `mj_step` leaves the sensors of the state it started from (one step
        old): `mj_forward` evaluates them, and the contacts, at the state
        published, with the torques applied over the last step (what an
        accelerometer feels while the last command is still applied)."""
        m, d = self.model, self.data
        mujoco.mj_forward(m, d)
        gyro = d.sensordata[self.gyro:self.gyro + 3].copy()
        accel = d.sensordata[self.accelerometer:self.accelerometer + 3].copy()
        q = d.qpos[self.qadr].copy()
        v = d.qvel[self.vadr].copy()
        wrenches = []
        for (name, body, _), w in zip(self.soles, self.sole_wrenches()):
            # A force-torque sensor fixed to the sole: the world wrench (at
            # the sole centre) in the sole link's axes.
            rot = d.xmat[body].reshape(3, 3)
            f, t = np.asarray(w["wrench"][:3]), np.asarray(w["wrench"][3:])
            wrenches.append([*(rot.T @ f), *(rot.T @ t)])
        noise.corrupt(q, v, gyro, accel, wrenches)
        imu = {"angular_velocity": list(gyro), "linear_acceleration": list(accel)}
        forces = [{"name": s[0], "wrench": list(w), "axes": "sensor"} for s, w in zip(self.soles, wrenches)]
        return d.time, list(q), (list(v) if noise.rates else []), imu, forces

    def truth(self):
        """Ground truth at the current state: [t, base position (3),
        quaternion x y z w (4), base linear velocity in the base frame (3),
        base angular velocity (3), right hand `r_wrist` position (3)]."""
        d = self.data
        w, x, y, z = d.qpos[3:7]
        rot = d.xmat[self.root].reshape(3, 3)
        hand = d.xpos[self.hand] if self.hand is not None else np.zeros(3)
        return [d.time, *d.qpos[0:3], x, y, z, w, *(rot.T @ d.qvel[0:3]), *d.qvel[3:6], *hand]

    def sole_wrenches(self):
        """Per sole: the floor's wrench on the robot, world axes, at the sole centre."""
        d, m = self.data, self.model
        out = [np.zeros(6) for _ in self.soles]
        f6 = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            if c.geom1 in self.geom_sole:
                k, sign = self.geom_sole[c.geom1], -1.0
            elif c.geom2 in self.geom_sole:
                k, sign = self.geom_sole[c.geom2], 1.0
            else:
                continue
            mujoco.mj_contactForce(m, d, i, f6)
            # The contact frame's rows are the normal (from geom1 to geom2)
            # and two tangents; the force is geom1's on geom2.
            f = sign * (c.frame.reshape(3, 3).T @ f6[:3])
            _, body, centre = self.soles[k]
            origin = d.xpos[body] + d.xmat[body].reshape(3, 3) @ centre
            out[k][:3] += f
            out[k][3:] += np.cross(c.pos - origin, f)
        return [{"name": self.soles[k][0], "wrench": list(out[k])} for k in range(len(self.soles))]

    def apply(self, tau):
        self.data.ctrl[self.act] = tau

    def advance(self):
        mujoco.mj_step(self.model, self.data)

    def com(self):
        return self.data.subtree_com[self.root].copy()

    def sole_positions(self):
        d = self.data
        return [d.xpos[b] + d.xmat[b].reshape(3, 3) @ c for _, b, c in self.soles]


class Noise:
    """Seeded sensor errors for `--hardware-like` (all zero by default):
    white noise on the gyro, accelerometer, encoders, joint rates and sole
    forces, a constant gyro bias of a seeded random direction; `rates`
    False sends no joint rates (the controller differences the positions)."""

    def __init__(self, args):
        self.rng = np.random.default_rng(args.seed)
        self.gyro, self.accel = args.gyro_noise, args.accel_noise
        self.encoder, self.force = args.encoder_noise, args.force_noise
        self.rate = args.rate_noise
        direction = self.rng.normal(size=3)
        self.bias = args.gyro_bias * direction / np.linalg.norm(direction)
        self.rates = not args.no_joint_rates

    def corrupt(self, q, v, gyro, accel, wrenches):
        r = self.rng
        gyro += self.bias
        if self.gyro:
            gyro += r.normal(0.0, self.gyro, 3)
        if self.accel:
            accel += r.normal(0.0, self.accel, 3)
        if self.encoder:
            q += r.normal(0.0, self.encoder, q.shape)
        if self.rate:
            v += r.normal(0.0, self.rate, v.shape)
        if self.force:
            for w in wrenches:
                w[:3] = list(np.asarray(w[:3]) + r.normal(0.0, self.force, 3))


class Hold:
    """The driver's own safe hold: contact-consistent gravity compensation
    plus a joint PD around the posture the hold began in.

    The gravity compensation is the static one: sole wrenches `f` of least
    norm that carry the base (`J_base^T f = h_base`, both soles' 6-D
    Jacobians at their centres), and the joint torques that go with them
    (`tau = h_joints - J_joints^T f`), so that the joints do not have to
    sag against the PD to carry the robot."""

    def __init__(self, plant, kp, kd):
        # Gains per joint: at most kp and kd, and at most what an explicit
        # PD at this time step keeps stable on the joint's own inertia
        # (`M_ii`, armature included, at the standing posture):
        # `kd dt / M_ii <= 0.3`, `kp dt^2 / M_ii <= 0.1`. Fixed gains
        # (300 N m/rad, 10 N m s/rad) make the 0.2 kg fingers oscillate at
        # the torque limit (25 rad/s) and the robot shuffle 3 cm in 5 s.
        m, d, dt = plant.model, plant.data, plant.model.opt.timestep
        mujoco.mj_forward(m, d)
        inertia = d.qM[m.dof_Madr[plant.vadr]]
        self.kd = np.minimum(kd, 0.3 * inertia / dt)
        self.kp = np.minimum(kp, 0.1 * inertia / dt**2)
        self.q0 = None
        self.plant = plant
        nv = m.nv
        self.jacp = np.zeros((3, nv))
        self.jacr = np.zeros((3, nv))

    def gravity(self):
        p, m, d = self.plant, self.plant.model, self.plant.data
        h = d.qfrc_bias
        rows = []
        for _, body, centre in p.soles:
            point = d.xpos[body] + d.xmat[body].reshape(3, 3) @ centre
            mujoco.mj_jac(m, d, self.jacp, self.jacr, point, body)
            rows.append(self.jacp.copy())
            rows.append(self.jacr.copy())
        jc = np.vstack(rows)  # (12, nv), world axes
        f, *_ = np.linalg.lstsq(jc[:, :6].T, h[:6], rcond=None)
        return h[p.vadr] - jc[:, p.vadr].T @ f

    def torques(self):
        d, p = self.plant.data, self.plant
        if self.q0 is None:
            self.q0 = d.qpos[p.qadr].copy()
        tau = self.gravity() + self.kp * (self.q0 - d.qpos[p.qadr]) - self.kd * d.qvel[p.vadr]
        return np.clip(tau, -p.effort, p.effort)

    def release(self):
        self.q0 = None


class Commands:
    """The newest command, written by the Zenoh callback, read by the loop."""

    def __init__(self, n):
        self.lock = threading.Lock()
        self.cond = threading.Condition(self.lock)
        self.latest = None  # (stamp, mode, tau ndarray, arrival monotonic)
        self.n = n
        self.refused = 0
        self.received = 0

    def on_sample(self, sample):
        try:
            msg = json.loads(sample.payload.to_bytes())
            mode = msg["mode"]
            tau = np.array(msg.get("tau", []), dtype=float)
            if mode == "torque" and (tau.shape != (self.n,) or not np.all(np.isfinite(tau))):
                raise ValueError(f"tau has {tau.size} values, expected {self.n}")
            if mode not in ("torque", "damping"):
                raise ValueError(f"unknown mode {mode}")
            stamp = float(msg["stamp"])
        except (ValueError, KeyError, TypeError) as e:
            with self.lock:
                self.refused += 1
            print(f"mujoco_driver: command refused: {e}", file=sys.stderr)
            return
        with self.cond:
            self.latest = (stamp, mode, tau, time.monotonic())
            self.received += 1
            self.cond.notify_all()

    def wait_for(self, stamp, timeout):
        deadline = time.monotonic() + timeout
        with self.cond:
            while self.latest is None or self.latest[0] < stamp - 1e-9:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self.cond.wait(left)
            return True

    def get(self):
        with self.lock:
            return self.latest


def zenoh_session(listen, connect):
    import zenoh

    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints", json.dumps(listen))
    conf.insert_json5("connect/endpoints", json.dumps(connect))
    return zenoh.open(conf)


def parse_push(text):
    """`AT:FX:DURATION[:LINK]`: world +x force FX (N) on LINK for DURATION s from AT s."""
    parts = text.split(":")
    return float(parts[0]), float(parts[1]), float(parts[2]), (parts[3] if len(parts) > 3 else "WAIST_R_S")


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="jvrc1")
    parser.add_argument("--robot-dir", default=None, help="default: robots/<robot> of this repository")
    parser.add_argument("--model", choices=["faithful", "naive"], default="faithful")
    parser.add_argument("--timestep", type=float, default=0.001, help="MuJoCo step = control period (s)")
    parser.add_argument("--armature-scale", type=float, default=TUNE["armature_scale"])
    parser.add_argument("--damping-scale", type=float, default=TUNE["damping_scale"])
    parser.add_argument("--friction", type=float, default=TUNE["friction"])
    parser.add_argument("--contact-time", type=float, default=TUNE["contact_time"], help="MuJoCo solref time constant (s)")
    parser.add_argument("--delay-steps", type=int, default=0,
                        help="apply each command this many steps late (a delay, deterministic under lockstep)")
    parser.add_argument("--trace", default=None, help="write t, base, CoM, sole wrenches every 10 ms (JSON lines)")
    parser.add_argument("--pace", choices=["realtime", "lockstep", "fast"], default="realtime")
    parser.add_argument("--lockstep-timeout", type=float, default=0.5, help="wall s to wait for a command")
    parser.add_argument("--command-timeout", type=float, default=0.02,
                        help="hold when the newest command is older than this (s: wall time, and robot time for its stamp)")
    parser.add_argument("--hold-kp", type=float, default=300.0, help="hold stiffness (N m/rad), at most")
    parser.add_argument("--hold-kd", type=float, default=10.0, help="hold damping (N m s/rad), at most")
    parser.add_argument("--hold-for", type=float, default=0.0,
                        help="keep the hold for this many seconds of MuJoCo time, commands or not: standing still "
                             "while the controller's base estimator converges (its gyro bias), as a robot on its "
                             "hold before control is enabled")
    parser.add_argument("--seconds", type=float, default=None,
                        help="stop after this much MuJoCo time under control (from the first command)")
    parser.add_argument("--first-command-timeout", type=float, default=math.inf,
                        help="give up when no command has come after this many wall seconds")
    parser.add_argument("--push", type=parse_push, default=None, metavar="AT:FX:DURATION[:LINK]",
                        help="a push (world +x) on a link AT s after the first command, as the push scenario's (0.5:80:0.1)")
    parser.add_argument("--no-zenoh", action="store_true", help="no controller: the hold only (model experiments)")
    parser.add_argument("--listen", action="append", default=None, help="Zenoh endpoint (default tcp/127.0.0.1:0)")
    parser.add_argument("--connect", action="append", default=None, help="Zenoh endpoint (default tcp/127.0.0.1:7447)")
    parser.add_argument("--report", default=None, help="write the run's figures (JSON) to this file")
    parser.add_argument("--print-mjcf", action="store_true")
    parser.add_argument("--hardware-like", action="store_true",
                        help="publish what hardware measures (joints, base IMU, sole wrenches in the soles' axes), "
                             "never the base: for strata controller --estimate-base")
    parser.add_argument("--truth", default=None,
                        help="write MuJoCo's base (and right hand) at every published stamp to this file (JSON)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the sensor errors (--hardware-like)")
    parser.add_argument("--gyro-noise", type=float, default=0.0, help="gyro white noise (rad/s, std per axis)")
    parser.add_argument("--gyro-bias", type=float, default=0.0, help="constant gyro bias (rad/s, seeded direction)")
    parser.add_argument("--accel-noise", type=float, default=0.0, help="accelerometer white noise (m/s^2, std)")
    parser.add_argument("--encoder-noise", type=float, default=0.0, help="joint position white noise (rad, std)")
    parser.add_argument("--rate-noise", type=float, default=0.0, help="joint rate white noise (rad/s, std)")
    parser.add_argument("--force-noise", type=float, default=0.0, help="sole force white noise (N, std per axis)")
    parser.add_argument("--no-joint-rates", action="store_true", help="send no joint rates (--hardware-like)")
    args = parser.parse_args()
    robot_dir = args.robot_dir or os.path.join(here, "..", "robots", args.robot)

    tune = {"armature_scale": args.armature_scale, "damping_scale": args.damping_scale,
            "friction": args.friction, "contact_time": args.contact_time}
    plant = Plant(robot_dir, args.robot, args.model == "naive", args.timestep, tune)
    trace = open(args.trace, "w") if args.trace else None
    if args.print_mjcf:
        print(plant.xml)
        return
    plant.stand()
    hold = Hold(plant, args.hold_kp, args.hold_kd)
    commands = Commands(len(plant.joints))
    push_body = None
    if args.push:
        push_body = mujoco.mj_name2id(plant.model, mujoco.mjtObj.mjOBJ_BODY, args.push[3])
        if push_body < 0:
            raise SystemExit(f"no link {args.push[3]}")

    session = publisher = None
    if not args.no_zenoh:
        session = zenoh_session(args.listen or ["tcp/127.0.0.1:0"], args.connect or ["tcp/127.0.0.1:7447"])
        session.declare_subscriber(f"strata/{args.robot}/command", commands.on_sample)
        publisher = session.declare_publisher(f"strata/{args.robot}/state")

    stats = {"push_at": None, "steps": 0, "held_steps": 0, "lockstep_timeouts": 0, "late_steps": 0, "diverged": False}
    com0 = plant.com()
    base0 = plant.data.qpos[0:7].copy()
    soles0 = plant.sole_positions()
    max_com = 0.0
    min_height = base0[2]
    max_slip = 0.0
    dt = plant.model.opt.timestep
    wall0 = time.monotonic()
    next_tick = wall0
    first_command_time = None
    wall_first = wall0
    delayed = collections.deque(maxlen=args.delay_steps + 1)

    noise = Noise(args)
    truth = [] if args.truth else None

    def publish():
        if args.hardware_like:
            stamp, q, v, imu, wrenches = plant.read_hardware(noise)
            msg = {"stamp": stamp, "q": q, "v": v, "imu": imu, "contact_forces": wrenches,
                   "dof_names": plant.dof_names}
        else:
            stamp, q, v, wrenches = plant.read()
            msg = {"stamp": stamp, "q": q, "v": v, "contact_forces": wrenches, "dof_names": plant.dof_names}
        if truth is not None:
            truth.append(plant.truth())
        publisher.put(json.dumps(msg))
        return stamp

    try:
        stamp = publish() if publisher else plant.data.time
        while True:
            start = 0.0 if args.no_zenoh else first_command_time
            if args.seconds is not None and start is not None and plant.data.time - start >= args.seconds - 0.5 * dt:
                break
            if start is None and time.monotonic() - wall0 > args.first_command_timeout:
                stats["no_controller"] = True
                print("mujoco_driver: no command from a controller", file=sys.stderr)
                break
            # Lock-step once the controller answers; real time before that,
            # so that simulated time does not run ahead while it starts.
            if args.pace == "lockstep" and publisher and commands.get() is not None:
                if not commands.wait_for(stamp, args.lockstep_timeout):
                    stats["lockstep_timeouts"] += 1
            elif args.pace == "realtime" or (args.pace == "lockstep" and publisher):
                now = time.monotonic()
                if next_tick > now:
                    time.sleep(next_tick - now)
                elif now - next_tick > dt:
                    stats["late_steps"] += 1
                    next_tick = now
                next_tick += dt
            latest = commands.get()
            if args.delay_steps:
                # A transport or actuator delay: the command applied is the
                # one that was newest `--delay-steps` steps ago.
                delayed.append(latest)
                latest = delayed[0] if len(delayed) > args.delay_steps else None
            fresh = (
                latest is not None
                and latest[1] == "torque"
                and time.monotonic() - latest[3] <= (args.lockstep_timeout if args.pace == "lockstep" else args.command_timeout)
                and plant.data.time - latest[0] <= args.command_timeout
                and plant.data.time >= args.hold_for - 0.5 * dt
            )
            if fresh:
                hold.release()
                tau = latest[2]
                if first_command_time is None:
                    # The figures are measured from here: under control.
                    first_command_time = plant.data.time
                    wall_first = time.monotonic()
                    com0, base0, soles0 = plant.com(), plant.data.qpos[0:7].copy(), plant.sole_positions()
                    max_com, max_slip, min_height = 0.0, 0.0, base0[2]
            else:
                tau = hold.torques()
                stats["held_steps"] += 1
            plant.apply(tau)
            plant.data.qfrc_applied[:] = 0
            if push_body is not None:
                at, fx, duration, _ = args.push
                since = plant.data.time - (first_command_time if first_command_time is not None else math.inf)
                if at <= since < at + duration:
                    if stats["push_at"] is None:
                        stats["push_at"] = since
                    # At the link origin, as the push scenario (not at the
                    # link's centre of mass, where `xfrc_applied` would put
                    # it: 0.24 m higher on WAIST_R_S).
                    d = plant.data
                    mujoco.mj_applyFT(plant.model, d, np.array([fx, 0.0, 0.0]), np.zeros(3),
                                      d.xpos[push_body].copy(), push_body, d.qfrc_applied)
            plant.advance()
            stats["steps"] += 1
            d = plant.data
            bad = d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0 or not np.all(np.isfinite(d.qpos))
            if bad or d.qpos[2] < base0[2] - 0.3:
                # MuJoCo resets the data when the accelerations blow up.
                stats["diverged"] = bool(bad)
                stats["fell"] = True
                print(f"mujoco_driver: {'diverged' if stats['diverged'] else 'fell'} at t = {d.time:.3f} s", file=sys.stderr)
                break
            c = plant.com()
            max_com = max(max_com, float(np.hypot(*(c - com0)[:2])))
            min_height = min(min_height, float(d.qpos[2]))
            for p0, p in zip(soles0, plant.sole_positions()):
                max_slip = max(max_slip, float(np.hypot(*(p - p0)[:2])))
            if trace and stats["steps"] % 10 == 0:
                trace.write(json.dumps({
                    "t": d.time, "base": list(d.qpos[0:7]), "com": list(c), "tau": list(tau),
                    "soles": [w["wrench"] for w in plant.sole_wrenches()],
                    "sole_pos": [list(p) for p in plant.sole_positions()],
                    "sole_z": [list(d.xmat[b].reshape(3, 3)[:, 2]) for _, b, _ in plant.soles],
                }) + "\n")
            if publisher:
                stamp = publish()
    except KeyboardInterrupt:
        pass
    wall = time.monotonic() - wall0
    d = plant.data
    c = plant.com()
    report = {
        "model": args.model,
        "pace": args.pace,
        "sim_time": d.time,
        "wall_time": wall,
        # MuJoCo time per wall time, under control (everything if no controller).
        "real_time_factor": (d.time - (first_command_time or 0.0)) / max(time.monotonic() - wall_first, 1e-9),
        "first_command_time": first_command_time,
        "commands_received": commands.received,
        "commands_refused": commands.refused,
        "base_drift": float(np.linalg.norm(d.qpos[0:3] - base0[0:3])),
        "base_height_change": float(d.qpos[2] - base0[2]),
        "min_base_height_change": min_height - float(base0[2]),
        "com_offset": float(np.hypot(*(c - com0)[:2])),
        "max_com_offset": max_com,
        "foot_slip": max(float(np.hypot(*(p - p0)[:2])) for p0, p in zip(soles0, plant.sole_positions())),
        "max_foot_slip": max_slip,
        "fell": stats.pop("fell", False),
        **stats,
    }
    report["hardware_like"] = args.hardware_like
    print(json.dumps(report))
    if truth is not None:
        with open(args.truth, "w") as f:
            json.dump({"columns": ["t", "x", "y", "z", "qx", "qy", "qz", "qw", "vx", "vy", "vz",
                                   "wx", "wy", "wz", "hand_x", "hand_y", "hand_z"], "rows": truth}, f)
    if args.report:
        with open(args.report, "w") as f:
            json.dump(report, f, indent=1)
    if session is not None:
        session.close()


if __name__ == "__main__":
    main()
