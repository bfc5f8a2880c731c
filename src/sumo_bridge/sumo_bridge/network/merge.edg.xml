<?xml version="1.0" encoding="UTF-8"?>
<!-- Highway priority 2, ramp priority 1: the ramp yields at the merge node. Speeds in m/s. -->
<edges>
  <edge id="hw_in"  from="hw_start"   to="merge"  priority="2" numLanes="1" speed="30.0"/>
  <edge id="ramp"   from="ramp_start" to="merge"  priority="1" numLanes="1" speed="30.0"/>
  <edge id="hw_out" from="merge"      to="hw_end" priority="2" numLanes="1" speed="30.0"/>
</edges>
