"""Writes IFC4 models from code (ifcopenshell.api): storeys, extruded elements, openings with doors and windows
in them, spaces, surface styles and materials. The tests' synthetic buildings and the scenario bench's
generated offices are made with it."""
import numpy as np


def translation(x, y, z):
    matrix = np.eye(4)
    matrix[:3, 3] = (x, y, z)
    return matrix


class IfcBuilder:
    """An IFC4 project in metres with one site and building; add storeys and elements to it."""

    def __init__(self, project_name="Synthetic"):
        import ifcopenshell.api.aggregate
        import ifcopenshell.api.context
        import ifcopenshell.api.project
        import ifcopenshell.api.root
        import ifcopenshell.api.unit

        api = ifcopenshell.api
        self.api = api
        self.f = api.project.create_file(version="IFC4")
        project = api.root.create_entity(self.f, ifc_class="IfcProject", name=project_name)
        api.unit.assign_unit(self.f, units=[api.unit.add_si_unit(self.f, unit_type="LENGTHUNIT")])
        model = api.context.add_context(self.f, context_type="Model")
        self.body = api.context.add_context(
            self.f, context_type="Model", context_identifier="Body", target_view="MODEL_VIEW", parent=model
        )
        self.site = api.root.create_entity(self.f, ifc_class="IfcSite", name="Site")
        self.building = api.root.create_entity(self.f, ifc_class="IfcBuilding", name="Building")
        api.aggregate.assign_object(self.f, products=[self.site], relating_object=project)
        api.aggregate.assign_object(self.f, products=[self.building], relating_object=self.site)
        self._styles = {}

    def storey(self, name, elevation):
        storey = self.api.root.create_entity(self.f, ifc_class="IfcBuildingStorey", name=name)
        storey.Elevation = elevation
        self.place(storey, translation(0, 0, elevation))
        self.api.aggregate.assign_object(self.f, products=[storey], relating_object=self.building)
        return storey

    def place(self, product, matrix):
        import ifcopenshell.api.geometry

        self.api.geometry.edit_object_placement(self.f, product=product, matrix=matrix)

    def point_list_curve(self, points, segments):
        point_list = self.f.createIfcCartesianPointList2D([tuple(map(float, p)) for p in points])
        return self.f.createIfcIndexedPolyCurve(point_list, segments, False)

    def polygon_curve(self, points):
        count = len(points)
        segments = [self.f.createIfcLineIndex((i + 1, (i + 1) % count + 1)) for i in range(count)]
        return self.point_list_curve(points, segments)

    def extrusion(self, curve, z0, depth):
        f = self.f
        profile = f.createIfcArbitraryClosedProfileDef("AREA", None, curve)
        position = f.createIfcAxis2Placement3D(f.createIfcCartesianPoint((0.0, 0.0, float(z0))))
        return f.createIfcExtrudedAreaSolid(profile, position, f.createIfcDirection((0.0, 0.0, 1.0)), float(depth))

    def rect_solid(self, rect, z0, z1):
        """An axis-aligned box (xmin, ymin, xmax, ymax) from z0 to z1, in the element's frame."""
        xmin, ymin, xmax, ymax = rect
        curve = self.polygon_curve([(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)])
        return self.extrusion(curve, z0, z1 - z0)

    def element(self, ifc_class, name, container, solids, matrix, style=None, **attributes):
        """An element of one or several solids (one Body representation), placed by `matrix`, contained in
        `container` (spaces are aggregated into it), optionally with a surface style."""
        import ifcopenshell.api.geometry
        import ifcopenshell.api.spatial

        if not isinstance(solids, (list, tuple)):
            solids = [solids]
        element = self.api.root.create_entity(self.f, ifc_class=ifc_class, name=name, **attributes)
        representation = self.f.createIfcShapeRepresentation(self.body, "Body", "SweptSolid", list(solids))
        self.place(element, matrix)
        self.api.geometry.assign_representation(self.f, product=element, representation=representation)
        if style is not None:
            for solid in solids:
                self.f.createIfcStyledItem(solid, [self._style(*style)], None)
        if container is not None:
            if ifc_class == "IfcSpace":
                self.api.aggregate.assign_object(self.f, products=[element], relating_object=container)
            else:
                self.api.spatial.assign_container(self.f, products=[element], relating_structure=container)
        return element

    def _style(self, name, rgb, transparency):
        key = (name, tuple(rgb), transparency)
        if key not in self._styles:
            f = self.f
            colour = f.createIfcColourRgb(None, *map(float, rgb))
            rendering = f.createIfcSurfaceStyleRendering(colour, float(transparency), None, None, None, None, None,
                                                         None, "NOTDEFINED")
            self._styles[key] = f.createIfcSurfaceStyle(name, "BOTH", [rendering])
        return self._styles[key]

    def box(self, ifc_class, name, container, rect, z0, z1, style=None, **attributes):
        """An axis-aligned box element: (xmin, ymin, xmax, ymax) from z0 to z1 (world z)."""
        return self.element(ifc_class, name, container, self.rect_solid(rect, 0.0, z1 - z0), translation(0, 0, z0),
                            style=style, **attributes)

    def material(self, element, name, category=None):
        import ifcopenshell.api.material

        key = ("material", name)
        if key not in self._styles:
            self._styles[key] = self.api.material.add_material(self.f, name=name, category=category)
        self.api.material.assign_material(self.f, products=[element], material=self._styles[key])

    def opening(self, host, rect, z0, z1, name="opening"):
        """A box-shaped opening cut into `host` (its world placement is the box's)."""
        import ifcopenshell.api.feature

        opening = self.box("IfcOpeningElement", name, None, rect, z0, z1)
        self.api.feature.add_feature(self.f, feature=opening, element=host)
        return opening

    def fill(self, opening, element):
        import ifcopenshell.api.feature

        self.api.feature.add_filling(self.f, opening=opening, element=element)

    def space(self, name, long_name, container, outline, z0, height):
        space = self.element("IfcSpace", name, container, self.extrusion(self.polygon_curve(outline), 0.0, height),
                             translation(0, 0, z0))
        space.LongName = long_name
        return space

    def write(self, path):
        self.f.write(str(path))
        return path
