<?xml version="1.0" encoding="UTF-8" standalone="no" ?>
<package format="1" xmlns="https://wiki.freecad.org/Package_Metadata">
  <name>DSCarver</name>
  <description>Fewest fixture setups, machinable patches and one continuous iso-scallop Fermat-spiral finishing path per patch, for 3+2-axis CNC in FreeCAD CAM (after Zhao et al., SIGGRAPH 2018).</description>
  <version>0.2.0</version>
  <date>2026-12-15</date>
  <!-- PUBLISHER: replace the address and the three URLs below with the real ones before publishing. -->
  <maintainer email="maintainers@dscarver.invalid">DSCarver maintainers</maintainer>
  <license file="LICENSE">LGPL-2.1-or-later</license>
  <url type="repository" branch="main">https://example.invalid/dscarver/dscarver-freecad</url>
  <url type="readme">https://example.invalid/dscarver/dscarver-freecad/blob/main/README.md</url>
  <url type="bugtracker">https://example.invalid/dscarver/dscarver-freecad/issues</url>
  <icon>resources/icons/dscarver.svg</icon>
  <depend type="python">numpy</depend>
  <depend type="python">scipy</depend>
  <depend type="python">matplotlib</depend>
  <depend type="python">scikit-sparse</depend>
  <depend type="python">openmesh</depend>
  <depend type="python">cgal</depend>
  <depend type="python">embreex</depend>
  <depend type="python">libigl</depend>
  <depend type="python">PyMaxflow</depend>
  <depend type="python">numba</depend>
  <depend type="python">gmsh</depend>
  <content>
    <workbench>
      <name>DSCarver</name>
      <classname>DSCarverWorkbench</classname>
      <subdirectory>./</subdirectory>
      <icon>resources/icons/dscarver.svg</icon>
      <freecadmin>0.20</freecadmin>
      <!-- 1.0 and 1.1 are not proven yet (their CAM API differs): not claimed before they are -->
      <freecadmax>0.21</freecadmax>
      <pythonmin>3.11</pythonmin>
      <tag>CAM</tag>
      <tag>Path</tag>
      <tag>5-axis</tag>
    </workbench>
  </content>
</package>
