<?xml version="1.0" encoding="UTF-8"?>
<!-- On-ramp merge: a one-lane ramp joins a one-lane highway at a priority junction at (0, 0).
     The highway runs along +x; the ramp starts 160 m before the merge node. -->
<nodes>
  <node id="hw_start"   x="-500.0" y="0.0"   type="priority"/>
  <node id="ramp_start" x="-158.4" y="-22.3" type="priority"/>
  <node id="merge"      x="0.0"    y="0.0"   type="priority"/>
  <node id="hw_end"     x="300.0"  y="0.0"   type="priority"/>
</nodes>
