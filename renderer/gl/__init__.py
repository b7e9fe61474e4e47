"""Everything that touches OpenGL: the context, programs, drawing and read-back."""
