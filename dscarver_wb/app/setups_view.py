"""Where documents saved before 0.2 find the setups view provider (their GuiDocument.xml names
this module); it lives in dscarver_wb.gui.setups_view."""

from ..gui.setups_view import ViewProviderSetups  # noqa: F401
