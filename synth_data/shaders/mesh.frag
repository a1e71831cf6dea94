#version 330 core
// The studio's fragment shader, in place of pyrender's physically based one (see
// synth_data/render.py). A mesh with vertex colours (the markers) is unlit: its colour,
// linear, through the 1/2.2 output gamma. Any other is Lambertian under pyrender's
// directional lights and ambient light, with the diffuse term of pyrender's shader
// (albedo (1 - 0.04) (1 - metallic) / pi per unit of radiance) and no specular lobe.

struct DirectionalLight {
    vec3 color;
    float intensity;
    vec3 direction;
};

struct Material {
    vec4 base_color_factor;
    float metallic_factor;
};

uniform Material material;
uniform DirectionalLight directional_lights[MAX_DIRECTIONAL_LIGHTS];
uniform int n_directional_lights;
uniform vec3 ambient_light;

in vec3 frag_normal;
#ifdef COLOR_0_LOC
in vec4 frag_color_0;
#endif

out vec4 frag_color;

const float PI = 3.141592653589793;
const float MIN_ROUGHNESS = 0.04;

void main()
{
#ifdef COLOR_0_LOC
    frag_color = vec4(pow(clamp(frag_color_0.rgb, 0.0, 1.0), vec3(1.0 / 2.2)), 1.0);
#else
    vec3 n = normalize(frag_normal);
    vec3 albedo = material.base_color_factor.rgb;
    vec3 diffuse = albedo * (1.0 - MIN_ROUGHNESS) * (1.0 - material.metallic_factor) / PI;
    vec3 color = albedo * ambient_light;
    for (int i = 0; i < n_directional_lights; i++) {
        float nl = max(dot(n, -directional_lights[i].direction), 0.0);
        color += nl * directional_lights[i].intensity * directional_lights[i].color * diffuse;
    }
    frag_color = vec4(pow(clamp(color, 0.0, 1.0), vec3(1.0 / 2.2)),
                      material.base_color_factor.a);
#endif
}
