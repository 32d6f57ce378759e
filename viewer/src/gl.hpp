#pragma once
// The one place GL headers are included: core-profile declarations only, entry points exported by
// glvnd's libOpenGL (GL_GLEXT_PROTOTYPES is set for this library in viewer/CMakeLists.txt).
#include <GL/glcorearb.h>
