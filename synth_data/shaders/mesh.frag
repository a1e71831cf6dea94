#version 330 core
// The studio's fragment shader, in place of pyrender's physically based one (see
// synth_data/render.py). A mesh with vertex colours and texture coordinates (a lit
// marker fan) is a painted ball: the pixel's ray is intersected with the ball and the
// surface there shaded, Lambert plus a Blinn-Phong highlight. A mesh with vertex
// colours alone (an unlit marker) is its colour, linear, through the 1/2.2 output
// gamma. Any other is Lambertian under pyrender's directional lights and ambient light,
// with the diffuse term of pyrender's shader (albedo (1 - 0.04) (1 - metallic) / pi per
// unit of radiance) and no specular lobe.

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
uniform vec3 cam_pos;

in vec3 frag_normal;
#ifdef COLOR_0_LOC
in vec4 frag_color_0;
#endif
#ifdef TEXCOORD_0_LOC
in vec3 frag_position;
in vec4 frag_ball;
#endif

out vec4 frag_color;

const float PI = 3.141592653589793;
const float MIN_ROUGHNESS = 0.04;
// The paint's highlight: Blinn-Phong exponent and specular reflectance.
const float SHININESS = 40.0;
const float SPECULAR = 0.25;

void main()
{
#ifdef TEXCOORD_0_LOC
    // the ray from the eye through this fragment, met with the ball (its nearest hit;
    // at the fan's corners, just outside the outline, the tangent point)
    vec3 ray = normalize(frag_position - cam_pos);
    vec3 to_eye = cam_pos - frag_ball.xyz;
    float b = dot(ray, to_eye);
    float disc = max(b * b - dot(to_eye, to_eye) + frag_ball.w * frag_ball.w, 0.0);
    vec3 hit = cam_pos + (-b - sqrt(disc)) * ray;
    vec3 n = normalize(hit - frag_ball.xyz);
    vec3 albedo = frag_color_0.rgb;
    vec3 diffuse = albedo * (1.0 - MIN_ROUGHNESS) / PI;
    vec3 color = albedo * ambient_light;
    for (int i = 0; i < n_directional_lights; i++) {
        vec3 l = -directional_lights[i].direction;
        float nl = max(dot(n, l), 0.0);
        float nh = max(dot(n, normalize(l - ray)), 0.0);
        vec3 radiance = directional_lights[i].intensity * directional_lights[i].color;
        color += nl * radiance * (diffuse + SPECULAR * pow(nh, SHININESS) / PI);
    }
    frag_color = vec4(pow(clamp(color, 0.0, 1.0), vec3(1.0 / 2.2)), 1.0);
#else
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
#endif
}
