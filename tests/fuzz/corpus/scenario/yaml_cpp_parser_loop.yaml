, y
c:
