"""The dashboard's Textual-free half: the training session, frames, and the models that
screens and widgets draw. Nothing here imports textual, so it is tested without a terminal."""
