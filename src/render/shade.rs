//! Shading in linear light: a key/fill/rim rig of directional lights plus a
//! hemisphere ambient, Lambert diffuse plus GGX specular (Walter et al. 2007,
//! "Microfacet models for refraction through rough surfaces"; height-correlated
//! Smith visibility, Heitz 2014; Schlick's Fresnel).
//!
//! Outgoing radiance at a point with albedo `a`, normal `n`, view `v`:
//! `L = a · ambient(n) + Σₖ Eₖ (n·lₖ) (a + π D(h) V(l, v) F(v·h))`,
//! so a white Lambert surface facing a light of intensity E reflects E.

use nalgebra::{Matrix3, Vector3};

/// Which frame a light direction is given in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LightSpace {
    /// Camera space (x right, y up, z towards the viewer): the light moves with the camera.
    Camera,
    /// World space.
    World,
}

/// A directional light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    /// Direction *towards* the light (need not be unit length).
    pub direction: Vector3<f64>,
    /// Linear RGB colour, multiplied by `intensity`.
    pub color: [f32; 3],
    pub intensity: f32,
    pub space: LightSpace,
}

/// Hemisphere ambient: `sky` for normals along `up`, `ground` opposite,
/// blended by `½ + ½ n·up`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HemisphereAmbient {
    pub sky: [f32; 3],
    pub ground: [f32; 3],
    pub up: Vector3<f64>,
    pub space: LightSpace,
}

/// The lights of a render.
#[derive(Clone, Debug, PartialEq)]
pub struct LightRig {
    pub lights: Vec<Light>,
    pub ambient: HemisphereAmbient,
}

impl Default for LightRig {
    /// [`LightRig::key_fill_rim`].
    fn default() -> Self {
        LightRig::key_fill_rim()
    }
}

impl LightRig {
    /// Three camera-relative lights: a warm key from the upper left front, a
    /// cool dim fill from the right, a rim from behind above; plus a soft
    /// sky/ground ambient. Follows the camera, so every view is lit alike.
    pub fn key_fill_rim() -> LightRig {
        LightRig {
            lights: vec![
                Light {
                    direction: Vector3::new(-0.65, 0.55, 0.5),
                    color: [1.0, 0.95, 0.88],
                    intensity: 1.15,
                    space: LightSpace::Camera,
                },
                Light {
                    direction: Vector3::new(0.8, -0.15, 0.55),
                    color: [0.78, 0.86, 1.0],
                    intensity: 0.22,
                    space: LightSpace::Camera,
                },
                Light {
                    direction: Vector3::new(0.3, 0.6, -0.75),
                    color: [1.0, 1.0, 1.0],
                    intensity: 0.7,
                    space: LightSpace::Camera,
                },
            ],
            ambient: HemisphereAmbient {
                sky: [0.1, 0.105, 0.12],
                ground: [0.04, 0.035, 0.03],
                up: Vector3::y(),
                space: LightSpace::Camera,
            },
        }
    }

    /// Only a uniform ambient of `level`: every surface shows its albedo × level.
    pub fn ambient_only(level: f32) -> LightRig {
        LightRig {
            lights: Vec::new(),
            ambient: HemisphereAmbient {
                sky: [level; 3],
                ground: [level; 3],
                up: Vector3::y(),
                space: LightSpace::Camera,
            },
        }
    }
}

/// Surface reflectance shared by the whole mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Perceptual roughness in [0.02, 1]; GGX α = roughness².
    pub roughness: f32,
    /// Reflectance at normal incidence (F0), 0 for no specular; 0.04 is plastic.
    pub specular: f32,
    /// Albedo factor for back faces (the inside of an open tube), in [0, 1]:
    /// a stand-in for the light a real interior does not receive, so that
    /// inside and outside read apart. 1 shades both sides alike.
    pub back_face: f32,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            roughness: 0.45,
            specular: 0.04,
            back_face: 0.7,
        }
    }
}

/// Lights converted to camera space and ready to evaluate.
pub(crate) struct Shader {
    lights: Vec<([f32; 3], [f32; 3])>,
    sky: [f32; 3],
    ground: [f32; 3],
    up: [f32; 3],
    alpha2: f32,
    f0: f32,
    pub(crate) back_face: f32,
}

fn to_camera(v: &Vector3<f64>, space: LightSpace, camera_from_world: &Matrix3<f64>) -> [f32; 3] {
    let c = match space {
        LightSpace::Camera => *v,
        LightSpace::World => camera_from_world * v,
    };
    let c = c.try_normalize(0.0).unwrap_or_else(Vector3::zeros);
    [c.x as f32, c.y as f32, c.z as f32]
}

#[inline]
pub(crate) fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
pub(crate) fn normalize(a: [f32; 3]) -> [f32; 3] {
    let l2 = dot(a, a);
    if l2 > 0.0 {
        let s = 1.0 / l2.sqrt();
        [a[0] * s, a[1] * s, a[2] * s]
    } else {
        [0.0; 3]
    }
}

impl Shader {
    pub(crate) fn new(
        rig: &LightRig,
        material: &Material,
        camera_from_world: &Matrix3<f64>,
    ) -> Shader {
        let lights = rig
            .lights
            .iter()
            .map(|l| {
                let d = to_camera(&l.direction, l.space, camera_from_world);
                (d, l.color.map(|c| c * l.intensity))
            })
            .filter(|(d, e)| dot(*d, *d) > 0.0 && e.iter().any(|&x| x != 0.0))
            .collect();
        let r = material.roughness.clamp(0.02, 1.0);
        Shader {
            lights,
            sky: rig.ambient.sky,
            ground: rig.ambient.ground,
            up: to_camera(&rig.ambient.up, rig.ambient.space, camera_from_world),
            alpha2: r * r * r * r,
            f0: material.specular.clamp(0.0, 1.0),
            back_face: material.back_face.clamp(0.0, 1.0),
        }
    }

    /// Radiance towards the viewer. `n`: unit shading normal, `v`: unit
    /// vector to the eye, both in camera space; `albedo` linear RGB.
    #[inline]
    pub(crate) fn radiance(&self, albedo: [f32; 3], n: [f32; 3], v: [f32; 3]) -> [f32; 3] {
        let t = 0.5 + 0.5 * dot(n, self.up);
        let mut out = [0.0f32; 3];
        for c in 0..3 {
            out[c] = albedo[c] * (self.ground[c] + (self.sky[c] - self.ground[c]) * t);
        }
        let nv = dot(n, v).max(1e-4);
        let a2 = self.alpha2;
        for (l, e) in &self.lights {
            let nl = dot(n, *l);
            if nl <= 0.0 {
                continue;
            }
            let mut spec = 0.0;
            if self.f0 > 0.0 {
                let h = normalize([l[0] + v[0], l[1] + v[1], l[2] + v[2]]);
                let nh = dot(n, h).max(0.0);
                let vh = dot(v, h).max(0.0);
                let d = nh * nh * (a2 - 1.0) + 1.0;
                let dist = a2 / (std::f32::consts::PI * d * d);
                let vis = 0.5
                    / (nl * (nv * nv * (1.0 - a2) + a2).sqrt()
                        + nv * (nl * nl * (1.0 - a2) + a2).sqrt());
                let f = self.f0 + (1.0 - self.f0) * (1.0 - vh).powi(5);
                spec = std::f32::consts::PI * dist * vis * f;
            }
            for c in 0..3 {
                out[c] += e[c] * nl * (albedo[c] + spec);
            }
        }
        out
    }
}
