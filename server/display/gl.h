// OpenGL 3.3 core entry points. Linux's libOpenGL (GLVND) exports every core
// function, so prototypes suffice and no loader library is needed; GLFW is
// told not to pull in the legacy <GL/gl.h>, which would clash.
#pragma once

#ifndef GL_GLEXT_PROTOTYPES
#define GL_GLEXT_PROTOTYPES 1
#endif
#include <GL/glcorearb.h>

#ifndef GLFW_INCLUDE_NONE
#define GLFW_INCLUDE_NONE
#endif
#include <GLFW/glfw3.h>
