"""Test extension: declares SurveyTask but, on purpose, maps it to nothing."""
from flyaq.extensions import Extension

extension = Extension("unmapped", ["unmapped.ecore"])
