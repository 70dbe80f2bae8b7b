# A high-friction well: the thesis's depths and muds in a slimmer hole.
name: high-friction
description: >-
  The thesis's 9220 m well drilled one hole size smaller: 9 5/8" casing to 7000 m and an
  8 1/2" open hole below it, with 5" drill pipe and 6 3/4" collars, the same two muds and the
  same riser. The annulus is about half as wide, so the friction is several times the
  thesis's (the other-wells chapter computes it). This well tests the thesis's hypothesis
  (section 9.2) that the model does better where BHP changes more with flow.
source: >-
  Standard API 5CT / API 5DP sizes: 9 5/8" 47 lb/ft casing, ID 8.681" = 0.2205 m; 8 1/2"
  bit = 0.2159 m; 5" 19.5 lb/ft drill pipe, ID 4.276" = 0.1086 m; 6 3/4" drill collars with a
  2 13/16" bore = 0.0714 m. Everything not listed is the thesis's well.
casing_id_m: 0.2205
casing_shoe_m: 7000.0
hole_diameter_m: 0.2159
pipe_od_m: 0.127
pipe_id_m: 0.1086
bha_od_m: 0.1715
bha_id_m: 0.0714
