"""Where documents saved before 0.2 find the accessibility view provider (their GuiDocument.xml
names this module); it lives in dscarver_wb.gui.accessibility_view."""

from ..gui.accessibility_view import ViewProviderAccessibility  # noqa: F401
