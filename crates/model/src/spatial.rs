//! Small fixed-size spatial algebra: 3-vectors, rotations, rigid transforms,
//! spatial motion and force vectors, rigid-body and articulated inertias.
//!
//! Conventions: spatial vectors are stored linear part first, then angular,
//! as on the wire (DESIGN.md §3). A transform named `a_from_b` maps
//! coordinates in frame `b` to frame `a`: `p_a = R p_b + t`.
//! Everything here is `Copy` and allocation-free.

use core::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// A 3-vector.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Vec3(pub [f64; 3]);

impl Vec3 {
    /// The zero vector.
    pub const ZERO: Vec3 = Vec3([0.0; 3]);

    /// Builds a vector from its components.
    #[inline(always)]
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Vec3([x, y, z])
    }
    /// The x component.
    #[inline(always)]
    pub fn x(&self) -> f64 {
        self.0[0]
    }
    /// The y component.
    #[inline(always)]
    pub fn y(&self) -> f64 {
        self.0[1]
    }
    /// The z component.
    #[inline(always)]
    pub fn z(&self) -> f64 {
        self.0[2]
    }
    /// Dot product.
    #[inline(always)]
    pub fn dot(&self, o: &Vec3) -> f64 {
        self.0[0] * o.0[0] + self.0[1] * o.0[1] + self.0[2] * o.0[2]
    }
    /// Cross product `self x o`.
    #[inline(always)]
    pub fn cross(&self, o: &Vec3) -> Vec3 {
        let a = &self.0;
        let b = &o.0;
        Vec3([
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ])
    }
    /// Euclidean norm.
    #[inline(always)]
    pub fn norm(&self) -> f64 {
        self.dot(self).sqrt()
    }
    /// Multiplies every component by `s`.
    #[inline(always)]
    pub fn scale(&self, s: f64) -> Vec3 {
        Vec3([self.0[0] * s, self.0[1] * s, self.0[2] * s])
    }
    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.0.iter().all(|x| x.is_finite())
    }
}

impl Add for Vec3 {
    type Output = Vec3;
    #[inline(always)]
    fn add(self, o: Vec3) -> Vec3 {
        Vec3([self.0[0] + o.0[0], self.0[1] + o.0[1], self.0[2] + o.0[2]])
    }
}
impl Sub for Vec3 {
    type Output = Vec3;
    #[inline(always)]
    fn sub(self, o: Vec3) -> Vec3 {
        Vec3([self.0[0] - o.0[0], self.0[1] - o.0[1], self.0[2] - o.0[2]])
    }
}
impl Neg for Vec3 {
    type Output = Vec3;
    #[inline(always)]
    fn neg(self) -> Vec3 {
        Vec3([-self.0[0], -self.0[1], -self.0[2]])
    }
}
impl AddAssign for Vec3 {
    #[inline(always)]
    fn add_assign(&mut self, o: Vec3) {
        *self = *self + o;
    }
}
impl SubAssign for Vec3 {
    #[inline(always)]
    fn sub_assign(&mut self, o: Vec3) {
        *self = *self - o;
    }
}
impl Mul<f64> for Vec3 {
    type Output = Vec3;
    #[inline(always)]
    fn mul(self, s: f64) -> Vec3 {
        self.scale(s)
    }
}

/// A 3x3 matrix, row-major (`m.0[row][col]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mat3(pub [[f64; 3]; 3]);

impl Default for Mat3 {
    fn default() -> Self {
        Mat3::IDENTITY
    }
}

impl Mat3 {
    /// The identity.
    pub const IDENTITY: Mat3 = Mat3([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
    /// The zero matrix.
    pub const ZERO: Mat3 = Mat3([[0.0; 3]; 3]);

    /// `self * v`.
    #[inline(always)]
    pub fn mul_vec(&self, v: &Vec3) -> Vec3 {
        let m = &self.0;
        let v = &v.0;
        Vec3([
            m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
            m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
            m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
        ])
    }
    /// `self^T * v`.
    #[inline(always)]
    pub fn tr_mul_vec(&self, v: &Vec3) -> Vec3 {
        let m = &self.0;
        let v = &v.0;
        Vec3([
            m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
            m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
            m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
        ])
    }
    /// `self * o`.
    #[inline(always)]
    pub fn mul_mat(&self, o: &Mat3) -> Mat3 {
        let mut r = [[0.0; 3]; 3];
        for (i, row) in r.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = self.0[i][0] * o.0[0][j] + self.0[i][1] * o.0[1][j] + self.0[i][2] * o.0[2][j];
            }
        }
        Mat3(r)
    }
    /// `self^T * o`.
    #[inline(always)]
    pub fn tr_mul_mat(&self, o: &Mat3) -> Mat3 {
        let mut r = [[0.0; 3]; 3];
        for (i, row) in r.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = self.0[0][i] * o.0[0][j] + self.0[1][i] * o.0[1][j] + self.0[2][i] * o.0[2][j];
            }
        }
        Mat3(r)
    }
    /// `self * o^T`.
    #[inline(always)]
    pub fn mul_mat_tr(&self, o: &Mat3) -> Mat3 {
        let mut r = [[0.0; 3]; 3];
        for (i, row) in r.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = self.0[i][0] * o.0[j][0] + self.0[i][1] * o.0[j][1] + self.0[i][2] * o.0[j][2];
            }
        }
        Mat3(r)
    }
    /// The transpose.
    #[inline(always)]
    pub fn transpose(&self) -> Mat3 {
        let m = &self.0;
        Mat3([
            [m[0][0], m[1][0], m[2][0]],
            [m[0][1], m[1][1], m[2][1]],
            [m[0][2], m[1][2], m[2][2]],
        ])
    }
    /// The skew-symmetric matrix `[v]x` with `[v]x w = v x w`.
    #[inline(always)]
    pub fn skew(v: &Vec3) -> Mat3 {
        let [x, y, z] = v.0;
        Mat3([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    }
    /// Element-wise sum.
    #[inline(always)]
    pub fn add(&self, o: &Mat3) -> Mat3 {
        let mut r = self.0;
        for (i, row) in r.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x += o.0[i][j];
            }
        }
        Mat3(r)
    }
    /// Element-wise difference.
    #[inline(always)]
    pub fn sub(&self, o: &Mat3) -> Mat3 {
        let mut r = self.0;
        for (i, row) in r.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x -= o.0[i][j];
            }
        }
        Mat3(r)
    }
    /// Multiplies every entry by `s`.
    #[inline(always)]
    pub fn scale(&self, s: f64) -> Mat3 {
        let mut r = self.0;
        for row in r.iter_mut() {
            for x in row.iter_mut() {
                *x *= s;
            }
        }
        Mat3(r)
    }
    /// Column `j`.
    #[inline(always)]
    pub fn col(&self, j: usize) -> Vec3 {
        Vec3([self.0[0][j], self.0[1][j], self.0[2][j]])
    }
    /// Rotation about a unit `axis` by `angle` (Rodrigues).
    pub fn from_axis_angle(axis: &Vec3, angle: f64) -> Mat3 {
        let (s, c) = angle.sin_cos();
        let t = 1.0 - c;
        let [x, y, z] = axis.0;
        Mat3([
            [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
            [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
            [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
        ])
    }
    /// Rotation from URDF roll-pitch-yaw (fixed axes X, then Y, then Z):
    /// `R = Rz(yaw) Ry(pitch) Rx(roll)`.
    pub fn from_rpy(roll: f64, pitch: f64, yaw: f64) -> Mat3 {
        let (sr, cr) = roll.sin_cos();
        let (sp, cp) = pitch.sin_cos();
        let (sy, cy) = yaw.sin_cos();
        Mat3([
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ])
    }
    /// Rotation matrix of a unit quaternion given as `[x, y, z, w]`.
    pub fn from_quaternion(q: &[f64; 4]) -> Mat3 {
        let [x, y, z, w] = *q;
        let (xx, yy, zz) = (x * x, y * y, z * z);
        let (xy, xz, yz) = (x * y, x * z, y * z);
        let (wx, wy, wz) = (w * x, w * y, w * z);
        Mat3([
            [1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy)],
            [2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx)],
            [2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy)],
        ])
    }
    /// Unit quaternion `[x, y, z, w]` (with `w >= 0`) of a rotation matrix.
    pub fn to_quaternion(&self) -> [f64; 4] {
        let m = &self.0;
        let tr = m[0][0] + m[1][1] + m[2][2];
        let q = if tr > 0.0 {
            let s = (tr + 1.0).sqrt() * 2.0;
            [
                (m[2][1] - m[1][2]) / s,
                (m[0][2] - m[2][0]) / s,
                (m[1][0] - m[0][1]) / s,
                0.25 * s,
            ]
        } else if m[0][0] > m[1][1] && m[0][0] > m[2][2] {
            let s = (1.0 + m[0][0] - m[1][1] - m[2][2]).sqrt() * 2.0;
            [
                0.25 * s,
                (m[0][1] + m[1][0]) / s,
                (m[0][2] + m[2][0]) / s,
                (m[2][1] - m[1][2]) / s,
            ]
        } else if m[1][1] > m[2][2] {
            let s = (1.0 + m[1][1] - m[0][0] - m[2][2]).sqrt() * 2.0;
            [
                (m[0][1] + m[1][0]) / s,
                0.25 * s,
                (m[1][2] + m[2][1]) / s,
                (m[0][2] - m[2][0]) / s,
            ]
        } else {
            let s = (1.0 + m[2][2] - m[0][0] - m[1][1]).sqrt() * 2.0;
            [
                (m[0][2] + m[2][0]) / s,
                (m[1][2] + m[2][1]) / s,
                0.25 * s,
                (m[1][0] - m[0][1]) / s,
            ]
        };
        let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
        let sign = if q[3] < 0.0 { -1.0 } else { 1.0 };
        [
            sign * q[0] / n,
            sign * q[1] / n,
            sign * q[2] / n,
            sign * q[3] / n,
        ]
    }
    /// SO(3) exponential: the rotation `exp([w]x)`.
    pub fn exp(w: &Vec3) -> Mat3 {
        let th = w.norm();
        if th < 1e-12 {
            return Mat3::IDENTITY.add(&Mat3::skew(w));
        }
        Mat3::from_axis_angle(&w.scale(1.0 / th), th)
    }
    /// SO(3) logarithm: the rotation vector `w` with `exp([w]x) = self`.
    pub fn log(&self) -> Vec3 {
        let m = &self.0;
        let tr = m[0][0] + m[1][1] + m[2][2];
        let cos = ((tr - 1.0) * 0.5).clamp(-1.0, 1.0);
        let th = cos.acos();
        let v = Vec3([m[2][1] - m[1][2], m[0][2] - m[2][0], m[1][0] - m[0][1]]);
        if th < 1e-6 {
            // sin(th)/th ~ 1 - th^2/6
            return v.scale(0.5 * (1.0 + th * th / 6.0));
        }
        if th > core::f64::consts::PI - 1e-6 {
            // Near pi the antisymmetric part vanishes; read the axis off the
            // symmetric part R = 2 a a^T - I.
            let mut k = 0;
            for i in 1..3 {
                if m[i][i] > m[k][k] {
                    k = i;
                }
            }
            let mut a = [0.0; 3];
            a[k] = ((m[k][k] + 1.0) * 0.5).max(0.0).sqrt();
            for i in 0..3 {
                if i != k {
                    a[i] = (m[i][k] + m[k][i]) / (4.0 * a[k]);
                }
            }
            let mut axis = Vec3(a);
            axis = axis.scale(1.0 / axis.norm());
            if axis.dot(&v) < 0.0 {
                axis = -axis;
            }
            return axis.scale(th);
        }
        v.scale(th / (2.0 * th.sin()))
    }
}

/// The shortest-arc rotation taking the +Z axis onto the direction of `d`,
/// as a unit quaternion `[x, y, z, w]`: with `u = d / |d|`,
/// `q = [Z x u, 1 + Z . u]` normalised (the half-angle form, no
/// trigonometry). The identity for `|d| < 1e-12`; half a turn about X when
/// `u` points down -Z (where the axis `Z x u` vanishes).
pub fn shortest_arc_from_z(d: &Vec3) -> [f64; 4] {
    let len = d.norm();
    if len < 1e-12 {
        return [0.0, 0.0, 0.0, 1.0];
    }
    let u = [d.0[0] / len, d.0[1] / len, d.0[2] / len];
    let w = 1.0 + u[2];
    if w < 1e-9 {
        return [1.0, 0.0, 0.0, 0.0];
    }
    let (x, y) = (-u[1], u[0]);
    let n = (x * x + y * y + w * w).sqrt();
    [x / n, y / n, 0.0, w / n]
}

/// A rigid transform `a_from_b`: `p_a = rotation * p_b + translation`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Se3 {
    /// Rotation of frame b's axes in frame a.
    pub rotation: Mat3,
    /// Origin of frame b in frame a.
    pub translation: Vec3,
}

impl Se3 {
    /// The identity transform.
    pub const IDENTITY: Se3 = Se3 {
        rotation: Mat3::IDENTITY,
        translation: Vec3::ZERO,
    };

    /// Builds a transform.
    #[inline(always)]
    pub const fn new(rotation: Mat3, translation: Vec3) -> Self {
        Se3 {
            rotation,
            translation,
        }
    }
    /// Composition: `a_from_b * b_from_c = a_from_c`.
    #[inline(always)]
    pub fn compose(&self, b_from_c: &Se3) -> Se3 {
        Se3 {
            rotation: self.rotation.mul_mat(&b_from_c.rotation),
            translation: self.rotation.mul_vec(&b_from_c.translation) + self.translation,
        }
    }
    /// The inverse `b_from_a`.
    #[inline(always)]
    pub fn inverse(&self) -> Se3 {
        let rt = self.rotation.transpose();
        Se3 {
            rotation: rt,
            translation: -rt.mul_vec(&self.translation),
        }
    }
    /// Maps a point of frame b to frame a.
    #[inline(always)]
    pub fn act_point(&self, p: &Vec3) -> Vec3 {
        self.rotation.mul_vec(p) + self.translation
    }
    /// Maps a point of frame a to frame b.
    #[inline(always)]
    pub fn inv_act_point(&self, p: &Vec3) -> Vec3 {
        self.rotation.tr_mul_vec(&(*p - self.translation))
    }
    /// Motion transform: a twist expressed in b, re-expressed in a.
    #[inline(always)]
    pub fn act_motion(&self, m: &Motion) -> Motion {
        let angular = self.rotation.mul_vec(&m.angular);
        let linear = self.rotation.mul_vec(&m.linear) + self.translation.cross(&angular);
        Motion { linear, angular }
    }
    /// Inverse motion transform: a twist expressed in a, re-expressed in b.
    #[inline(always)]
    pub fn inv_act_motion(&self, m: &Motion) -> Motion {
        let lin = m.linear - self.translation.cross(&m.angular);
        Motion {
            linear: self.rotation.tr_mul_vec(&lin),
            angular: self.rotation.tr_mul_vec(&m.angular),
        }
    }
    /// Force transform: a wrench expressed in b, re-expressed in a.
    #[inline(always)]
    pub fn act_force(&self, f: &Force) -> Force {
        let linear = self.rotation.mul_vec(&f.linear);
        let angular = self.rotation.mul_vec(&f.angular) + self.translation.cross(&linear);
        Force { linear, angular }
    }
    /// SE(3) exponential of a twist `(v, w)` expressed in the moving frame.
    pub fn exp(m: &Motion) -> Se3 {
        let w = m.angular;
        let th = w.norm();
        let r = Mat3::exp(&w);
        let wx = Mat3::skew(&w);
        let wx2 = wx.mul_mat(&wx);
        // V = I + (1 - cos)/th^2 [w] + (th - sin)/th^3 [w]^2
        let (c1, c2) = if th < 1e-6 {
            (0.5 - th * th / 24.0, 1.0 / 6.0 - th * th / 120.0)
        } else {
            (
                (1.0 - th.cos()) / (th * th),
                (th - th.sin()) / (th * th * th),
            )
        };
        let v = Mat3::IDENTITY.add(&wx.scale(c1)).add(&wx2.scale(c2));
        Se3 {
            rotation: r,
            translation: v.mul_vec(&m.linear),
        }
    }
    /// SE(3) logarithm: the twist `(v, w)` with `exp(v, w) = self`.
    pub fn log(&self) -> Motion {
        let w = self.rotation.log();
        let th = w.norm();
        let wx = Mat3::skew(&w);
        let wx2 = wx.mul_mat(&wx);
        // V^-1 = I - [w]/2 + (1/th^2)(1 - (th sin)/(2(1 - cos))) [w]^2
        let c = if th < 1e-6 {
            1.0 / 12.0 + th * th / 720.0
        } else {
            (1.0 - th * th.sin() / (2.0 * (1.0 - th.cos()))) / (th * th)
        };
        let vinv = Mat3::IDENTITY.sub(&wx.scale(0.5)).add(&wx2.scale(c));
        Motion {
            linear: vinv.mul_vec(&self.translation),
            angular: w,
        }
    }
}

/// A spatial motion vector (twist or spatial acceleration): linear part of
/// the velocity of the point at the frame origin, then angular velocity.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Motion {
    /// Linear part.
    pub linear: Vec3,
    /// Angular part.
    pub angular: Vec3,
}

impl Motion {
    /// The zero twist.
    pub const ZERO: Motion = Motion {
        linear: Vec3::ZERO,
        angular: Vec3::ZERO,
    };

    /// Builds a motion from its parts.
    #[inline(always)]
    pub const fn new(linear: Vec3, angular: Vec3) -> Self {
        Motion { linear, angular }
    }
    /// Spatial cross product for motions: `self x m`.
    #[inline(always)]
    pub fn cross_motion(&self, m: &Motion) -> Motion {
        Motion {
            linear: self.angular.cross(&m.linear) + self.linear.cross(&m.angular),
            angular: self.angular.cross(&m.angular),
        }
    }
    /// Spatial cross product for forces: `self x* f`.
    #[inline(always)]
    pub fn cross_force(&self, f: &Force) -> Force {
        Force {
            linear: self.angular.cross(&f.linear),
            angular: self.angular.cross(&f.angular) + self.linear.cross(&f.linear),
        }
    }
    /// Power pairing `self . f`.
    #[inline(always)]
    pub fn dot_force(&self, f: &Force) -> f64 {
        self.linear.dot(&f.linear) + self.angular.dot(&f.angular)
    }
    /// Multiplies both parts by `s`.
    #[inline(always)]
    pub fn scale(&self, s: f64) -> Motion {
        Motion {
            linear: self.linear.scale(s),
            angular: self.angular.scale(s),
        }
    }
    /// As a 6-array, linear first.
    #[inline(always)]
    pub fn to_array(&self) -> [f64; 6] {
        let (l, a) = (self.linear.0, self.angular.0);
        [l[0], l[1], l[2], a[0], a[1], a[2]]
    }
    /// From a 6-array, linear first.
    #[inline(always)]
    pub fn from_array(x: &[f64; 6]) -> Motion {
        Motion {
            linear: Vec3([x[0], x[1], x[2]]),
            angular: Vec3([x[3], x[4], x[5]]),
        }
    }
}

impl Add for Motion {
    type Output = Motion;
    #[inline(always)]
    fn add(self, o: Motion) -> Motion {
        Motion {
            linear: self.linear + o.linear,
            angular: self.angular + o.angular,
        }
    }
}
impl Sub for Motion {
    type Output = Motion;
    #[inline(always)]
    fn sub(self, o: Motion) -> Motion {
        Motion {
            linear: self.linear - o.linear,
            angular: self.angular - o.angular,
        }
    }
}
impl AddAssign for Motion {
    #[inline(always)]
    fn add_assign(&mut self, o: Motion) {
        self.linear += o.linear;
        self.angular += o.angular;
    }
}

/// A spatial force vector (wrench): force, then moment about the frame origin.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Force {
    /// Linear part (force).
    pub linear: Vec3,
    /// Angular part (moment about the frame origin).
    pub angular: Vec3,
}

impl Force {
    /// The zero wrench.
    pub const ZERO: Force = Force {
        linear: Vec3::ZERO,
        angular: Vec3::ZERO,
    };

    /// Builds a wrench from its parts.
    #[inline(always)]
    pub const fn new(linear: Vec3, angular: Vec3) -> Self {
        Force { linear, angular }
    }
    /// As a 6-array, linear first.
    #[inline(always)]
    pub fn to_array(&self) -> [f64; 6] {
        let (l, a) = (self.linear.0, self.angular.0);
        [l[0], l[1], l[2], a[0], a[1], a[2]]
    }
}

impl Add for Force {
    type Output = Force;
    #[inline(always)]
    fn add(self, o: Force) -> Force {
        Force {
            linear: self.linear + o.linear,
            angular: self.angular + o.angular,
        }
    }
}
impl Sub for Force {
    type Output = Force;
    #[inline(always)]
    fn sub(self, o: Force) -> Force {
        Force {
            linear: self.linear - o.linear,
            angular: self.angular - o.angular,
        }
    }
}
impl AddAssign for Force {
    #[inline(always)]
    fn add_assign(&mut self, o: Force) {
        self.linear += o.linear;
        self.angular += o.angular;
    }
}
impl SubAssign for Force {
    #[inline(always)]
    fn sub_assign(&mut self, o: Force) {
        self.linear -= o.linear;
        self.angular -= o.angular;
    }
}

/// Rigid-body inertia about a frame origin, in the additive form
/// `(m, h = m c, I_o)` where `c` is the centre of mass and
/// `I_o = I_c + m [c]x^T [c]x` the rotational inertia about the origin.
/// Sums of such inertias (composite bodies) stay in this form.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Inertia {
    /// Mass `m` (kg).
    pub mass: f64,
    /// First moment of mass `h = m c` (kg m).
    pub first_moment: Vec3,
    /// Rotational inertia about the frame origin `I_o` (kg m^2).
    pub rotational: Mat3,
}

impl Inertia {
    /// The zero inertia.
    pub const ZERO: Inertia = Inertia {
        mass: 0.0,
        first_moment: Vec3::ZERO,
        rotational: Mat3::ZERO,
    };

    /// From mass, centre of mass and rotational inertia about the centre of mass.
    pub fn from_com(mass: f64, com: Vec3, inertia_at_com: Mat3) -> Self {
        let cx = Mat3::skew(&com);
        Inertia {
            mass,
            first_moment: com.scale(mass),
            rotational: inertia_at_com.sub(&cx.mul_mat(&cx).scale(mass)),
        }
    }
    /// Centre of mass (the origin for a massless body).
    pub fn com(&self) -> Vec3 {
        if self.mass > 0.0 {
            self.first_moment.scale(1.0 / self.mass)
        } else {
            Vec3::ZERO
        }
    }
    /// Momentum `I v` of a twist `v` expressed in the same frame.
    #[inline(always)]
    pub fn mul_motion(&self, v: &Motion) -> Force {
        let h = &self.first_moment;
        Force {
            linear: v.linear.scale(self.mass) + v.angular.cross(h),
            angular: self.rotational.mul_vec(&v.angular) + h.cross(&v.linear),
        }
    }
    /// Re-expresses an inertia given in frame b in frame a, for `a_from_b = self`.
    #[inline(always)]
    pub fn transformed(&self, a_from_b: &Se3) -> Inertia {
        let r = &a_from_b.rotation;
        let p = a_from_b.translation;
        let h = r.mul_vec(&self.first_moment);
        // R I R^T, exploiting symmetry of the result.
        let ri = r.mul_mat(&self.rotational);
        let mut out = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in i..3 {
                let x = ri.0[i][0] * r.0[j][0] + ri.0[i][1] * r.0[j][1] + ri.0[i][2] * r.0[j][2];
                out[i][j] = x;
            }
        }
        // Parallel axis with the offset p and the rotated first moment h:
        // I_a = R I R^T - m [p]x[p]x - [p]x[h]x - [h]x[p]x, and
        // [a]x[b]x = b a^T - (a.b) 1, so
        // I_a = R I R^T - m (p p^T - |p|^2 1) - (h p^T + p h^T) + 2 (p.h) 1.
        let m = self.mass;
        let diag = m * p.dot(&p) + 2.0 * p.dot(&h);
        for i in 0..3 {
            for j in i..3 {
                let mut x = out[i][j] - m * p.0[i] * p.0[j] - (h.0[i] * p.0[j] + p.0[i] * h.0[j]);
                if i == j {
                    x += diag;
                }
                out[i][j] = x;
                out[j][i] = x;
            }
        }
        Inertia {
            mass: m,
            first_moment: h + p.scale(m),
            rotational: Mat3(out),
        }
    }
    /// Element-wise sum (inertias of rigidly joined bodies in one frame).
    #[inline(always)]
    pub fn add(&self, o: &Inertia) -> Inertia {
        Inertia {
            mass: self.mass + o.mass,
            first_moment: self.first_moment + o.first_moment,
            rotational: self.rotational.add(&o.rotational),
        }
    }
    /// As a dense 6x6 matrix (linear rows first).
    pub fn to_matrix(&self) -> Mat6 {
        let mut m = Mat6::ZERO;
        let hx = Mat3::skew(&self.first_moment);
        for i in 0..3 {
            m.0[i][i] = self.mass;
            for j in 0..3 {
                // upper-right: f_lin = m v - [h]x w ; lower-left: f_ang = [h]x v + I w
                m.0[i][3 + j] = -hx.0[i][j];
                m.0[3 + i][j] = hx.0[i][j];
                m.0[3 + i][3 + j] = self.rotational.0[i][j];
            }
        }
        m
    }
}

/// A dense 6x6 matrix (articulated-body inertias), linear rows/cols first.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mat6(pub [[f64; 6]; 6]);

impl Default for Mat6 {
    fn default() -> Self {
        Mat6::ZERO
    }
}

impl Mat6 {
    /// The zero matrix.
    pub const ZERO: Mat6 = Mat6([[0.0; 6]; 6]);

    /// `self * v` for a motion, giving a force.
    #[inline(always)]
    pub fn mul_motion(&self, v: &Motion) -> Force {
        let x = v.to_array();
        let mut y = [0.0; 6];
        for (i, yi) in y.iter_mut().enumerate() {
            let r = &self.0[i];
            *yi = r[0] * x[0] + r[1] * x[1] + r[2] * x[2] + r[3] * x[3] + r[4] * x[4] + r[5] * x[5];
        }
        Force {
            linear: Vec3([y[0], y[1], y[2]]),
            angular: Vec3([y[3], y[4], y[5]]),
        }
    }
    /// Congruence `X* self X^-1` that re-expresses an articulated inertia given
    /// in frame b in frame a, for `a_from_b = x`. Works block-wise.
    pub fn transformed(&self, x: &Se3) -> Mat6 {
        let blk = |r0: usize, c0: usize| {
            let mut b = [[0.0; 3]; 3];
            for (i, row) in b.iter_mut().enumerate() {
                row.copy_from_slice(&self.0[r0 + i][c0..c0 + 3]);
            }
            Mat3(b)
        };
        let r = &x.rotation;
        // rotate: [[R M R^T, R H R^T], [R H^T R^T, R I R^T]]
        let m = r.mul_mat(&blk(0, 0)).mul_mat_tr(r);
        let h = r.mul_mat(&blk(0, 3)).mul_mat_tr(r);
        let ii = r.mul_mat(&blk(3, 3)).mul_mat_tr(r);
        // translate with P = [p]x: H' = H - M P, I' = I + P H - H^T P - P M P
        let p = Mat3::skew(&x.translation);
        let mp = m.mul_mat(&p);
        let h2 = h.sub(&mp);
        let ph = p.mul_mat(&h);
        let i2 = ii.add(&ph).add(&ph.transpose()).sub(&p.mul_mat(&mp));
        let mut out = Mat6::ZERO;
        for i in 0..3 {
            for j in 0..3 {
                out.0[i][j] = m.0[i][j];
                out.0[i][3 + j] = h2.0[i][j];
                out.0[3 + j][i] = h2.0[i][j];
                out.0[3 + i][3 + j] = i2.0[i][j];
            }
        }
        out
    }
    /// Element-wise `self += o`.
    #[inline(always)]
    pub fn add_assign(&mut self, o: &Mat6) {
        for i in 0..6 {
            for j in 0..6 {
                self.0[i][j] += o.0[i][j];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &Mat3, b: &Mat3, tol: f64) -> bool {
        (0..3).all(|i| (0..3).all(|j| (a.0[i][j] - b.0[i][j]).abs() < tol))
    }

    #[test]
    fn quaternion_round_trip_and_exp_log_are_inverse() {
        let w = Vec3::new(0.3, -1.1, 0.7);
        let r = Mat3::exp(&w);
        assert!((r.log() - w).norm() < 1e-12);
        let q = r.to_quaternion();
        assert!(close(&Mat3::from_quaternion(&q), &r, 1e-12));
        let m = Motion::new(Vec3::new(0.5, 0.1, -0.4), w);
        let back = Se3::exp(&m).log();
        assert!((back.linear - m.linear).norm() < 1e-12);
        assert!((back.angular - m.angular).norm() < 1e-12);
    }

    #[test]
    fn log_is_accurate_near_pi() {
        let w = Vec3::new(0.0, 0.0, core::f64::consts::PI - 1e-9);
        assert!((Mat3::exp(&w).log() - w).norm() < 1e-6);
    }

    #[test]
    fn inertia_transform_matches_dense_congruence() {
        let i = Inertia::from_com(
            2.0,
            Vec3::new(0.1, -0.2, 0.3),
            Mat3([[0.3, 0.01, 0.02], [0.01, 0.4, 0.03], [0.02, 0.03, 0.5]]),
        );
        let x = Se3::new(
            Mat3::exp(&Vec3::new(0.4, 0.2, -0.3)),
            Vec3::new(0.5, -0.7, 0.2),
        );
        let a = i.transformed(&x).to_matrix();
        let b = i.to_matrix().transformed(&x);
        for r in 0..6 {
            for c in 0..6 {
                assert!((a.0[r][c] - b.0[r][c]).abs() < 1e-12, "{r} {c}");
            }
        }
        // Momentum is frame-covariant: X* (I v_b) = I_a (X v_b).
        let v = Motion::new(Vec3::new(0.1, 0.2, 0.3), Vec3::new(-0.3, 0.5, 0.9));
        let lhs = x.act_force(&i.mul_motion(&v));
        let rhs = i.transformed(&x).mul_motion(&x.act_motion(&v));
        assert!((lhs.linear - rhs.linear).norm() < 1e-12);
        assert!((lhs.angular - rhs.angular).norm() < 1e-12);
    }

    #[test]
    fn the_shortest_arc_from_z_turns_z_onto_the_direction() {
        for d in [
            Vec3::new(0.3, -0.2, 0.5),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 2.0),
            Vec3::new(0.1, 0.2, -3.0),
            Vec3::new(0.0, 0.0, -1.0),
        ] {
            let q = shortest_arc_from_z(&d);
            let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
            assert!((n - 1.0).abs() < 1e-12, "{d:?}");
            let z = Mat3::from_quaternion(&q).col(2);
            assert!((z - d.scale(1.0 / d.norm())).norm() < 1e-9, "{d:?}");
        }
        assert_eq!(shortest_arc_from_z(&Vec3::ZERO), [0.0, 0.0, 0.0, 1.0]);
    }
}
