"""Animation of synthesised motion.

- :mod:`dancebench.animate.bvh` -- ``motion.bvh`` for BVH readers and Blender;
- :mod:`dancebench.animate.stick` -- ``animation.mp4``, a 3D stick figure with the music.
"""
