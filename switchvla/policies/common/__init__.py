"""What the policies share: flow matching, ensembling, normalisation, images, language."""
