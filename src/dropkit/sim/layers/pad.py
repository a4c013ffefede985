"""Layer ``pad``: the rail pad / fastening, a spring between the rail point above the support
and the sleeper (Hou et al. Sec. 2.2.3, Table 1: ``[pad]``), Kelvin–Voigt or viscoelastic
(:mod:`dropkit.viscoelastic`: a loss factor, a standard linear solid stated as EN 13146-9 /
DIN 45673-1 data sheets state it, a Maxwell series). Calibrated in stage 1: stiffness 4e7–2e8
N/m, damping 1e4–1e5 N s/m (dropkit choice after Table 1 of Hou et al. and typical track
values), and the damping model's keys (:func:`dropkit.layer_spec.spring_keys`)."""

from __future__ import annotations

from dropkit.layer_spec import spring_layer

LAYER = spring_layer("pad", base=False, stiffness_bounds=(4e7, 2e8),
                     damping_bounds=(1e4, 1e5), site_factor=False, order=10)
