"""placeholder"""
def deconflict(*a, **k):
    raise NotImplementedError
