"""Prediction from shipped checkpoints: the slice-then-volume pipeline (``pipeline``), an
ensemble member with a variance head (``heteroscedastic``) and ParaView export of a prediction
(``paraview``)."""
