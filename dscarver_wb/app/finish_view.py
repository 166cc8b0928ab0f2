"""Where documents saved before 0.2 find the finishing op's view provider and page (their
GuiDocument.xml and the op view's saved state name this module); they live in
dscarver_wb.gui.finish_view."""

from ..gui.finish_view import FinishPage, ViewProviderFermatFinish  # noqa: F401
