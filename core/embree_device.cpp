// placeholder so core links; replaced as modules land
