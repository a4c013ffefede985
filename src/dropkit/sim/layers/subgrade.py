"""Base ``subgrade``: a spring from the layer above to the fixed ground (Hou et al. Table 1:
``[subgrade]``), Kelvin–Voigt or viscoelastic (:mod:`dropkit.viscoelastic`). Its force is the
base force. Calibrated in stage 1 (stiffness 3e7–3e8 N/m, damping 3e3–1e5 N s/m, the damping
model's keys) and by a site factor on its stiffness in stage 2."""

from __future__ import annotations

from dropkit.layer_spec import spring_layer

LAYER = spring_layer("subgrade", base=True, stiffness_bounds=(3e7, 3e8),
                     damping_bounds=(3e3, 1e5), site_factor=True, order=40)
