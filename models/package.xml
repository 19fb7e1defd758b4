<?xml version="1.0"?>
<!-- Lets Drake resolve package://drake_imitation/<file> to this folder. -->
<package format="2">
  <name>drake_imitation</name>
  <version>0.1.0</version>
  <description>
    Robot and scene models (SDFormat 1.9, primitive geometry only) for the
    drake_imitation package: a 7-DoF human arm, a 6-DoF Schunk-like arm,
    a cup, a table and a target pad.
  </description>
  <maintainer email="drake-imitation@example.com">drake_imitation</maintainer>
  <license>BSD-3-Clause</license>
</package>
