"""Off-screen rendering of a trajectory in one water condition: the GL back end (``gl``), the
arena (``scene``, with procedural textures and meshes from ``props``), the listener camera
(``camera``), the underwater image formation (``optics``), the speaker's visibility in the
final image (``visibility``) and the clip renderer that ties them together (``renderer``).

Call :func:`aqua_sim.render.gl.ensure_backend` before MuJoCo makes a GL context; the renderer
does so itself.
"""
