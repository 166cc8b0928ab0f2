"""A carve's results in FreeCAD's interpreter: staged, checked and put in place as one result.
A disk that fills while the sheet is written (ENOSPC injected at the write call, for machines
where no tmpfs can be mounted; tests/test_outputs.py fills a real one) and a program cut short
leave the earlier result as it was.

unittest classes, so that FreeCAD's own runner (freecadcmd -t TestDSCarver) runs them too."""

import errno
import hashlib
import json
import os
import shutil
import tempfile
import unittest
from unittest import mock

import FreeCAD

from dscarver_wb import results
from dscarver_wb.app import carve
from dscarver_wb.app.carve import CarveOptions, carve_document, write_outputs
from dscarver_wb.core.samples.models import blob

QUICK = dict(accessibility={"CellCount": 300, "DirectionCount": 200, "OrientationCount": 150},
             finish={"HeatIterations": 1, "RefineIterations": 2, "PointSpacing": 0.3})


def digest(folder):
    return {name: hashlib.sha256(open(os.path.join(folder, name), "rb").read()).hexdigest()
            for name in sorted(os.listdir(folder))}


class TestResultsWrittenWholeOrNotAtAll(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.folder = tempfile.mkdtemp()
        cls.mesh = blob(3)
        cls.carving = carve_document(cls.mesh, CarveOptions(scallop=0.3, **QUICK))
        cls.out = os.path.join(cls.folder, "result")
        folder = results.ResultFolder(cls.out)
        folder.check()
        write_outputs(cls.carving, folder, "blob.stl")
        cls.before = digest(cls.out)

    @classmethod
    def tearDownClass(cls):
        FreeCAD.closeDocument(cls.carving.document.Name)
        shutil.rmtree(cls.folder, ignore_errors=True)

    def staging_left(self):
        return [n for n in os.listdir(self.folder) if n.startswith(results.STAGING_PREFIX)]

    def test_the_result_lists_its_files_and_the_sheet_knows_its_part(self):
        listed = json.load(open(os.path.join(self.out, results.MANIFEST)))["files"]
        self.assertEqual(sorted(listed), sorted(n for n in os.listdir(self.out) if n != results.MANIFEST))
        sheet = json.load(open(os.path.join(self.out, "blob-setups.json")))
        from dscarver_wb.core.geometry.mesh import mesh_digest
        self.assertEqual(sheet["model_sha256"], mesh_digest(self.mesh.vertices, self.mesh.faces))

    def test_a_disk_full_while_writing_the_sheet_leaves_the_earlier_result(self):
        real = carve.write_text

        def full(path, text):
            if path.endswith("-setups.json"):
                raise OSError(errno.ENOSPC, "No space left on device", path)
            real(path, text)

        with mock.patch.object(carve, "write_text", full):
            with self.assertRaises(results.WriteError) as caught:
                write_outputs(self.carving, results.ResultFolder(self.out), "blob.stl")
        self.assertIn("the disk is full: the new result needs more than", str(caught.exception))
        self.assertEqual(digest(self.out), self.before)
        self.assertEqual(self.staging_left(), [])

    def test_a_program_without_its_end_is_refused_and_the_earlier_result_kept(self):
        real = carve.cam.post_job

        def cut_short(job, post, path):
            text = real(job, post, path)
            short = text[: len(text) // 2]
            with open(path, "w") as out:
                out.write(short)
            return short

        with mock.patch.object(carve.cam, "post_job", cut_short):
            with self.assertRaises(results.WriteError) as caught:
                write_outputs(self.carving, results.ResultFolder(self.out), "blob.stl")
        self.assertIn("does not end with its program end", str(caught.exception))
        self.assertEqual(digest(self.out), self.before)
        self.assertEqual(self.staging_left(), [])


if __name__ == "__main__":
    unittest.main()
