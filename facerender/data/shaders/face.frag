#version 330 core
// facerender's fragment shader, used in place of pyrender's PBR mesh.frag for the face: soft wrapped
// Lambert diffuse plus a faint Blinn-Phong highlight from each directional light, ambient fill, no
// shadows; vertex colours are linear (facerender linearises them), output is gamma 2.2 like pyrender's.

struct DirectionalLight {
    vec3 color;
    float intensity;
    vec3 direction;
};

struct Material {
    vec4 base_color_factor;
    float metallic_factor;
    float roughness_factor;
};

uniform Material material;
uniform DirectionalLight directional_lights[MAX_DIRECTIONAL_LIGHTS];
uniform int n_directional_lights;
uniform vec3 cam_pos;
uniform vec3 ambient_light;

in vec3 frag_position;
in vec3 frag_normal;
in vec4 color_multiplier;

out vec4 frag_color;

const float WRAP = 0.25;  // light wraps a little past the terminator: soft, shadow-free shading

void main()
{
    vec3 n = normalize(frag_normal);
    vec3 v = normalize(cam_pos - frag_position);
    vec3 albedo = color_multiplier.rgb * material.base_color_factor.rgb;
    float rough = clamp(material.roughness_factor, 0.05, 1.0);
    float shininess = 2.0 / (rough * rough * rough * rough) - 2.0;  // Blinn-Phong exponent from roughness
    float spec_weight = 0.04 * (shininess + 8.0) / 25.1327;         // energy-normalised, dielectric F0 = 0.04

    vec3 color = albedo * ambient_light;
    for (int i = 0; i < n_directional_lights; i++) {
        vec3 l = -normalize(directional_lights[i].direction);
        vec3 radiance = directional_lights[i].color * directional_lights[i].intensity;
        float nl = dot(n, l);
        float diffuse = max((nl + WRAP) / (1.0 + WRAP), 0.0);
        vec3 h = normalize(l + v);
        float spec = nl > 0.0 ? spec_weight * pow(max(dot(n, h), 0.0), shininess) * nl : 0.0;
        color += radiance * (albedo * diffuse + vec3(spec));
    }
    color = clamp(color, 0.0, 1.0);
    frag_color = vec4(pow(color, vec3(1.0 / 2.2)), color_multiplier.a * material.base_color_factor.a);
}
