"""How the 3-D view is lit and shaded: what each frame of a browser's renderer costs.

viser's defaults (an environment map, cascaded shadows, standard materials) are cheap on
a GPU, but in software WebGL a frame of the task scene took seconds. :class:`ViewStyle`
says what the server asks for, and :data:`PARTICIPANT` is the style of a participant's
view; the viewer applies it when it adds the scene (:class:`app.sim.viewer.stream.SceneStream`).
More: docs/design.md section 3.1 and "app/sim/viewer/style.py"; the figures are in
docs/performance.md, "bench client".
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import viser

Material = Literal["standard", "toon3", "toon5"]
HDRI = Literal["apartment", "city", "dawn", "forest", "lobby", "night", "park", "studio", "sunset", "warehouse"]


@dataclass(frozen=True)
class ViewStyle:
    """Lights, shadows and materials of a view.

    ``shadows``: the default light casts shadows and the meshes cast and receive them;
    ``environment``: a viser HDRI preset for image-based lighting, or None for none
    (``"viser-default"``: leave viser's own default, the "city" map);
    ``ambient``: intensity of an ambient light that stands in for the environment's
    fill light, 0 for none; ``material``: viser's mesh
    material; ``flat_shading``: per-face normals; ``simplify_cell`` [m]: meshes simplified by
    vertex clustering at this cell size (:func:`app.sim.viewer.meshes.cluster`), 0: as
    they are, and parts of at most ``simplify_min_faces`` faces always as they are;
    ``shadow_casters``: with shadows, only these bodies cast one and only static
    bodies receive them (None: every mesh casts and receives).
    """

    shadows: bool = True
    environment: HDRI | Literal["viser-default"] | None = "viser-default"
    ambient: float = 0.0
    material: Material = "standard"
    flat_shading: bool = False
    simplify_cell: float = 0.0
    simplify_min_faces: int = 2000
    shadow_casters: frozenset[str] | None = None

    def apply(self, server: viser.ViserServer) -> None:
        """Send the lights and the environment to ``server``'s clients (now and later ones)."""
        scene = server.scene
        scene.configure_default_lights(enabled=True, cast_shadow=self.shadows)
        if self.environment != "viser-default":
            scene.configure_environment_map(hdri=self.environment)
        if self.ambient > 0.0:
            scene.add_light_ambient("/lights/fill", intensity=self.ambient)


#: what viser draws when the server sets nothing (the code before issue 14's render work)
VISER_DEFAULT = ViewStyle()

#: A participant's view: what each change bought was measured one at a time in chromium's
#: software WebGL (``python -m bench.view_render``; figures in docs/performance.md, "bench
#: client"). No shadows: even shadows cast only by the hand, the fingers and the cup halved
#: the frame rate; an ambient light stands in for the environment map's fill. The Panda's
#: meshes are simplified at 8 mm (144k triangles to 39k). The arm, the fingers, the cup, the
#: bin and the table keep their colours and smooth shading: the toon material was a little
#: faster, but its three flat tones hide the shape of a link. view-reporter.js does the
#: browser's part where the renderer is software (no antialiasing, half the pixels).
PARTICIPANT = ViewStyle(shadows=False, environment=None, ambient=1.0, simplify_cell=0.008)
