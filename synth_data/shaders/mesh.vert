#version 330 core
// The studio's vertex shader, in place of pyrender's (see synth_data/render.py): poses
// are rigid (rotation and translation), so a normal turns with the model matrix itself.
// pyrender substitutes the *_LOC names and resolves the #ifdef lines before compiling.
// A lit marker fan (one with texture coordinates) carries its ball's centre in the
// normal attribute and its radius in the first texture coordinate, drawn at the
// identity pose (synth_data/render.py).

layout(location = 0) in vec3 position;
layout(location = NORMAL_LOC) in vec3 normal;
#ifdef COLOR_0_LOC
layout(location = COLOR_0_LOC) in vec4 color_0;
#endif
#ifdef TEXCOORD_0_LOC
layout(location = TEXCOORD_0_LOC) in vec2 texcoord_0;
#endif
layout(location = INST_M_LOC) in mat4 inst_m;

uniform mat4 M;
uniform mat4 V;
uniform mat4 P;

out vec3 frag_normal;
#ifdef COLOR_0_LOC
out vec4 frag_color_0;
#endif
#ifdef TEXCOORD_0_LOC
out vec3 frag_position;
out vec4 frag_ball;
#endif

void main()
{
    mat4 model = M * inst_m;
    gl_Position = P * V * model * vec4(position, 1.0);
    frag_normal = mat3(model) * normal;
#ifdef COLOR_0_LOC
    frag_color_0 = color_0;
#endif
#ifdef TEXCOORD_0_LOC
    frag_position = (model * vec4(position, 1.0)).xyz;
    frag_ball = vec4((model * vec4(normal, 1.0)).xyz, texcoord_0.x);
#endif
}
