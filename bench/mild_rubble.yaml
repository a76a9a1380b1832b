# A mild rubble for `tigerbug tune` studies (bench/tune.py): a seeded random surface, 4 mm RMS,
# 8 cm features (the default rubble, 10 mm / 5 mm, is beyond the 30 mm swings). No seed here:
# each walk's seed draws the surface, so held-out seeds walk surfaces never tuned on.
kind: rubble
rms: 0.004
feature: 0.08
