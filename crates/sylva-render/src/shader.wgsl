// Sylva's shaders: lit skinned meshes (Lambert bark, Phong leaves), their
// textured forms (bark base colour and normal map, alpha-tested leaf cards),
// the ground, the shadow pass, unlit lines and points.
//
// Lighting reproduces three.js's legacy (pre colour-management) model that the
// assignment's reference renders used: colours are display-encoded values and
// are shaded as given; `params.x` = 1 decodes the result to linear when the
// target is an sRGB format, so the stored pixel equals the shaded value.

struct Globals {
    view_proj: mat4x4<f32>,
    light_view_proj: mat4x4<f32>,
    camera_pos: vec4<f32>,
    viewport: vec4<f32>,     // width, height, 1/width, 1/height
    sun_dir: vec4<f32>,      // unit vector towards the light; w = 1 when there is a sun
    sun_color: vec4<f32>,    // colour * intensity; w = 1 when it casts shadows
    ambient: vec4<f32>,
    hemi_sky: vec4<f32>,     // colour * intensity
    hemi_ground: vec4<f32>,  // colour * intensity
    params: vec4<f32>,       // x: decode to linear, y: shadow bias (depth), z: shadow texel (uv), w: output (0 lit, 1 albedo, 2 normals)
};

@group(0) @binding(0) var<uniform> g: Globals;
@group(0) @binding(1) var shadow_map: texture_depth_2d;
@group(0) @binding(2) var shadow_sampler: sampler_comparison;

struct Material {
    color: vec4<f32>,
    specular: vec4<f32>,     // rgb, w = shininess
    flags: vec4<f32>,        // x: phong, y: double-sided, z: ground half size, w: receives shadows
};
@group(1) @binding(0) var<uniform> material: Material;

struct Joint {
    rotation: vec4<f32>,     // unit quaternion (x, y, z, w)
    translation: vec4<f32>,
};
@group(2) @binding(0) var<storage, read> joints: array<Joint>;

// Group 3 (textured meshes): base colour (sRGB, so samples are linear
// light), tangent-space normal map (linear, glTF convention) and their sampler.
@group(3) @binding(0) var base_tex: texture_2d<f32>;
@group(3) @binding(1) var normal_tex: texture_2d<f32>;
@group(3) @binding(2) var surface_sampler: sampler;

fn quat_rotate(q: vec4<f32>, v: vec3<f32>) -> vec3<f32> {
    let t = 2.0 * cross(q.xyz, v);
    return v + q.w * t + cross(q.xyz, t);
}

struct MeshIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) joint: vec2<u32>,
    @location(3) weight: vec2<f32>,
};

// The textured meshes' second vertex buffer: texture coordinate and tangent
// (xyz along +u, w = +-1 the handedness: w * cross(normal, tangent) runs
// along +v; w = 0 when the mesh has no tangents).
struct SurfaceIn {
    @location(4) uv: vec2<f32>,
    @location(5) tangent: vec4<f32>,
};

struct Skinned {
    position: vec3<f32>,
    normal: vec3<f32>,
};

// Linear blend skinning: p' = sum w_k (R_k p + t_k), n' = normalize(sum w_k R_k n).
fn skin(v: MeshIn) -> Skinned {
    let a = joints[v.joint.x];
    let b = joints[v.joint.y];
    let p = v.weight.x * (quat_rotate(a.rotation, v.position) + a.translation.xyz)
          + v.weight.y * (quat_rotate(b.rotation, v.position) + b.translation.xyz);
    let n = v.weight.x * quat_rotate(a.rotation, v.normal)
          + v.weight.y * quat_rotate(b.rotation, v.normal);
    var out: Skinned;
    out.position = p;
    out.normal = n;
    return out;
}

struct MeshOut {
    @builtin(position) @invariant clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
};

// A direction (the tangent) turned by the vertex's joints as its normal is.
fn skin_direction(v: MeshIn, d: vec3<f32>) -> vec3<f32> {
    let a = joints[v.joint.x];
    let b = joints[v.joint.y];
    return v.weight.x * quat_rotate(a.rotation, d) + v.weight.y * quat_rotate(b.rotation, d);
}

struct TexturedOut {
    @builtin(position) @invariant clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) tangent: vec4<f32>,
};

@vertex
fn mesh_tex_vs(v: MeshIn, surface: SurfaceIn) -> TexturedOut {
    let s = skin(v);
    var out: TexturedOut;
    out.clip = g.view_proj * vec4<f32>(s.position, 1.0);
    out.world = s.position;
    out.normal = s.normal;
    out.uv = surface.uv;
    out.tangent = vec4<f32>(skin_direction(v, surface.tangent.xyz), surface.tangent.w);
    return out;
}

struct ShadowTexturedOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

@vertex
fn shadow_tex_vs(v: MeshIn, surface: SurfaceIn) -> ShadowTexturedOut {
    let s = skin(v);
    var out: ShadowTexturedOut;
    out.clip = g.light_view_proj * vec4<f32>(s.position, 1.0);
    out.uv = surface.uv;
    return out;
}

// Leaf cards are cut where the atlas's alpha is under one half, in the
// shadow map (card-shaped shadows) as in the colour pass.
@fragment
fn shadow_cutout_fs(in: ShadowTexturedOut) {
    if (textureSample(base_tex, surface_sampler, in.uv).a < 0.5) {
        discard;
    }
}

@vertex
fn mesh_vs(v: MeshIn) -> MeshOut {
    let s = skin(v);
    var out: MeshOut;
    out.clip = g.view_proj * vec4<f32>(s.position, 1.0);
    out.world = s.position;
    out.normal = s.normal;
    return out;
}

// Depth pre-pass: the same position as mesh_vs (invariant), so the shaded
// pass can test LessEqual without writing and shade each pixel once.
@vertex
fn prepass_vs(v: MeshIn) -> @builtin(position) @invariant vec4<f32> {
    let s = skin(v);
    return g.view_proj * vec4<f32>(s.position, 1.0);
}

// The pre-pass writes no colour (its target's write mask is empty).
@fragment
fn depth_fs() -> @location(0) vec4<f32> {
    return vec4<f32>(0.0);
}

@vertex
fn shadow_vs(v: MeshIn) -> @builtin(position) vec4<f32> {
    let s = skin(v);
    return g.light_view_proj * vec4<f32>(s.position, 1.0);
}

@vertex
fn ground_vs(@builtin(vertex_index) i: u32) -> MeshOut {
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(-1.0, 1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(1.0, -1.0),
    );
    let c = corners[i] * material.flags.z;
    let p = vec3<f32>(c.x, 0.0, c.y);
    var out: MeshOut;
    out.clip = g.view_proj * vec4<f32>(p, 1.0);
    out.world = p;
    out.normal = vec3<f32>(0.0, 1.0, 0.0);
    return out;
}

// Fraction of the sun that reaches `world`: 3x3 PCF over a hardware-filtered
// comparison, outside the shadow camera: fully lit (as three.js).
fn sun_visibility(world: vec3<f32>) -> f32 {
    if (g.sun_color.w < 0.5) {
        return 1.0;
    }
    let lp = g.light_view_proj * vec4<f32>(world, 1.0);
    let ndc = lp.xyz / lp.w;
    let uv = vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
    if (uv.x < 0.0 || uv.x > 1.0 || uv.y < 0.0 || uv.y > 1.0 || ndc.z > 1.0 || ndc.z < 0.0) {
        return 1.0;
    }
    let depth = ndc.z - g.params.y;
    let texel = g.params.z;
    var sum = 0.0;
    for (var dy = -1; dy <= 1; dy = dy + 1) {
        for (var dx = -1; dx <= 1; dx = dx + 1) {
            let o = vec2<f32>(f32(dx), f32(dy)) * texel;
            sum = sum + textureSampleCompareLevel(shadow_map, shadow_sampler, uv + o, depth);
        }
    }
    return sum / 9.0;
}

fn srgb_to_linear(c: vec3<f32>) -> vec3<f32> {
    let lo = c / 12.92;
    let hi = pow((c + vec3<f32>(0.055)) / 1.055, vec3<f32>(2.4));
    return select(hi, lo, c <= vec3<f32>(0.04045));
}

fn encode(c: vec3<f32>) -> vec4<f32> {
    let d = clamp(c, vec3<f32>(0.0), vec3<f32>(1.0));
    if (g.params.x > 0.5) {
        return vec4<f32>(srgb_to_linear(d), 1.0);
    }
    return vec4<f32>(d, 1.0);
}

fn linear_to_srgb(c: vec3<f32>) -> vec3<f32> {
    let lo = c * 12.92;
    let hi = 1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - vec3<f32>(0.055);
    return select(hi, lo, c <= vec3<f32>(0.0031308));
}

@fragment
fn mesh_fs(in: MeshOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    var n = normalize(in.normal);
    if (material.flags.y > 0.5 && !front) {
        n = -n;
    }
    return shade(material.color.rgb, n, in.world, 0.0);
}

// A texture's colour as the legacy model shades it: display-encoded.
fn albedo_of(texel: vec4<f32>) -> vec3<f32> {
    return linear_to_srgb(texel.rgb);
}

// Bark: the base colour texture for the material's colour, the normal map
// in the frame of the interpolated normal and tangent (Gram-Schmidt); the
// map's +Y points toward the image's top row, -v, so against the bitangent.
@fragment
fn bark_tex_fs(in: TexturedOut) -> @location(0) vec4<f32> {
    let base = textureSample(base_tex, surface_sampler, in.uv);
    let mapped = textureSample(normal_tex, surface_sampler, in.uv).xyz * 2.0 - vec3<f32>(1.0);
    var n = normalize(in.normal);
    let along = in.tangent.xyz - n * dot(n, in.tangent.xyz);
    if (abs(in.tangent.w) > 0.5 && dot(along, along) > 1e-12) {
        let t = normalize(along);
        let b = sign(in.tangent.w) * cross(n, t);
        n = normalize(t * mapped.x - b * mapped.y + n * mapped.z);
    }
    return shade(albedo_of(base), n, in.world, 0.0);
}

// How much of the sun a thin leaf lets through to its other side.
const LEAF_TRANSLUCENCY: f32 = 0.6;

// Leaf cards: the atlas's colour, cut at alpha one half, lit on both sides;
// cards with tangents (an impostor's) through the normal map beside the
// atlas, as the bark (leaf cards have none: their normal stays).
@fragment
fn leaf_tex_fs(in: TexturedOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let texel = textureSample(base_tex, surface_sampler, in.uv);
    if (texel.a < 0.5) {
        discard;
    }
    var n = normalize(in.normal);
    let along = in.tangent.xyz - n * dot(n, in.tangent.xyz);
    if (abs(in.tangent.w) > 0.5 && dot(along, along) > 1e-12) {
        let mapped = textureSample(normal_tex, surface_sampler, in.uv).xyz * 2.0 - vec3<f32>(1.0);
        let t = normalize(along);
        let b = sign(in.tangent.w) * cross(n, t);
        n = normalize(t * mapped.x - b * mapped.y + n * mapped.z);
    }
    if (!front) {
        n = -n;
    }
    return shade(albedo_of(texel), n, in.world, LEAF_TRANSLUCENCY);
}

// The alpha-tested leaves' depth pre-pass: the same cut, no colour.
@fragment
fn cutout_fs(in: TexturedOut) -> @location(0) vec4<f32> {
    if (textureSample(base_tex, surface_sampler, in.uv).a < 0.5) {
        discard;
    }
    return vec4<f32>(0.0);
}

// The legacy model's light at `world` on a surface of `albedo` facing `n`;
// `translucency` of the sun reaching the back of the surface passes through.
// An impostor's passes take the unlit colour or the normal instead.
fn shade(albedo: vec3<f32>, n: vec3<f32>, world: vec3<f32>, translucency: f32) -> vec4<f32> {
    if (g.params.w > 1.5) {
        return encode(n * 0.5 + vec3<f32>(0.5));
    }
    if (g.params.w > 0.5) {
        return encode(albedo);
    }
    // Ambient and hemisphere (three.js: mix(ground, sky, 0.5 * n.y + 0.5)).
    var irradiance = g.ambient.rgb + mix(g.hemi_ground.rgb, g.hemi_sky.rgb, 0.5 * n.y + 0.5);
    var specular = vec3<f32>(0.0);
    if (g.sun_dir.w > 0.5) {
        let l = g.sun_dir.xyz;
        let dot_nl = max(dot(n, l), 0.0) + translucency * max(-dot(n, l), 0.0);
        var visible = 1.0;
        if (material.flags.w > 0.5) {
            visible = sun_visibility(world);
        }
        let direct = g.sun_color.rgb * dot_nl * visible;
        irradiance = irradiance + direct;
        if (material.flags.x > 0.5) {
            // Blinn-Phong as three.js: F_Schlick * 1/4 * D_BlinnPhong, times pi (legacy lights).
            let v = normalize(g.camera_pos.xyz - world);
            let h = normalize(l + v);
            let dot_nh = max(dot(n, h), 0.0);
            let dot_vh = max(dot(v, h), 0.0);
            let f0 = material.specular.rgb;
            let fresnel = f0 + (vec3<f32>(1.0) - f0) * pow(1.0 - dot_vh, 5.0);
            let shininess = material.specular.w;
            let d = (shininess * 0.5 + 1.0) * pow(dot_nh, shininess);
            specular = direct * fresnel * 0.25 * d;
        }
    }
    return encode(albedo * irradiance + specular);
}

struct ColorOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec3<f32>,
};

@vertex
fn line_vs(@location(0) position: vec3<f32>, @location(1) color: vec4<f32>) -> ColorOut {
    var out: ColorOut;
    out.clip = g.view_proj * vec4<f32>(position, 1.0);
    out.color = color.rgb;
    return out;
}

// Points as screen-aligned squares of `size` world units at their depth:
// three.js's gl_PointSize = size * (height / 2) / depth, i.e. a clip-space
// half-extent of size * height / (2 width) in x and size / 2 in y.
@vertex
fn point_vs(
    @builtin(vertex_index) i: u32,
    @location(0) position: vec3<f32>,
    @location(1) size: f32,
    @location(2) color: vec4<f32>,
) -> ColorOut {
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
    );
    var clip = g.view_proj * vec4<f32>(position, 1.0);
    let c = corners[i];
    clip.x = clip.x + c.x * size * 0.5 * g.viewport.y * g.viewport.z;
    clip.y = clip.y + c.y * size * 0.5;
    var out: ColorOut;
    out.clip = clip;
    out.color = color.rgb;
    return out;
}

@fragment
fn color_fs(in: ColorOut) -> @location(0) vec4<f32> {
    return encode(in.color);
}
