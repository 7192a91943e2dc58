"""sample student 'crashy': hangs on import (an endless loop left in)."""
while True:
    pass
