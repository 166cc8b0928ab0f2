<?xml version="1.0" encoding="UTF-8" standalone="no" ?>
<package format="1" xmlns="https://wiki.freecad.org/Package_Metadata">
  <name>DSCarver</name>
  <description>Fewest fixture setups, machinable patches and one continuous iso-scallop Fermat-spiral finishing path per patch, for 3+2-axis CNC in FreeCAD CAM (after Zhao et al., SIGGRAPH 2018).</description>
  <version>0.1.0</version>
  <date>2026-12-14</date>
  <maintainer email="maintainers@dscarver.invalid">DSCarver maintainers</maintainer>
  <license file="README.md">LGPL-2.1-or-later</license>
  <icon>resources/icons/dscarver.svg</icon>
  <depend>numpy</depend>
  <depend>scipy</depend>
  <depend>openmesh</depend>
  <depend>cgal</depend>
  <content>
    <workbench>
      <name>DSCarver</name>
      <classname>DSCarverWorkbench</classname>
      <subdirectory>./</subdirectory>
      <icon>resources/icons/dscarver.svg</icon>
      <freecadmin>0.20</freecadmin>
      <tag>CAM</tag>
      <tag>Path</tag>
      <tag>5-axis</tag>
    </workbench>
  </content>
</package>
