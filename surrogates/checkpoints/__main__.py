"""``python -m surrogates.checkpoints``: export, inspect and card a checkpoint (see ``loading.main``)."""

import sys

from .export import main

sys.exit(main())
