#version 330 core
// facerender's vertex shader, used in place of pyrender's mesh.vert for the face.
// Same attribute layout and uniforms as pyrender; the normal matrix is the model matrix itself (the face
// only moves rigidly), which spares llvmpipe a 4x4 inverse per vertex.

layout(location = 0) in vec3 position;
layout(location = NORMAL_LOC) in vec3 normal;
layout(location = COLOR_0_LOC) in vec4 color_0;
layout(location = INST_M_LOC) in mat4 inst_m;

uniform mat4 M;
uniform mat4 V;
uniform mat4 P;

out vec3 frag_position;
out vec3 frag_normal;
out vec4 color_multiplier;

void main()
{
    mat4 model = M * inst_m;
    vec4 world = model * vec4(position, 1.0);
    gl_Position = P * V * world;
    frag_position = world.xyz;
    frag_normal = mat3(model) * normal;
    color_multiplier = color_0;
}
