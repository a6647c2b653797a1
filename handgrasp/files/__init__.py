"""Files: grasp files (plain contacts) and hand grasp documents, read into a typed
:class:`~handgrasp.core.spec.GraspSpec`. See ``docs/grasp_files.md`` and ``docs/hand_documents.md``."""
